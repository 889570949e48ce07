#include "pathformer/perception/height_grid_segmenter.h"

#include <algorithm>
#include <cmath>

namespace pathformer {

HeightGridSegmenter::HeightGridSegmenter(const Config& config) : config_(config) {
  if (!ValidateConfig(config_).ok()) config_ = Config();  // callers validate first; never a bad grid
  const Config& c = config_;
  nx_ = static_cast<int>(std::ceil((c.x_max_m - c.x_min_m) / c.cell_m));
  ny_ = static_cast<int>(std::ceil((c.y_max_m - c.y_min_m) / c.cell_m));
  x0_ = static_cast<float>(c.x_min_m);
  y0_ = static_cast<float>(c.y_min_m);
  inv_cell_ = static_cast<float>(1.0 / c.cell_m);
  min_h_ = static_cast<float>(c.min_height_m);
  max_h_ = static_cast<float>(c.max_height_m);
  acc_.assign(static_cast<size_t>(nx_) * ny_, Acc());
  label_.assign(acc_.size(), -1);
  touched_.reserve(acc_.size());
  stack_.reserve(acc_.size());
  cells_.reserve(acc_.size());
}

Status HeightGridSegmenter::ValidateConfig(const Config& c) {
  if (!(c.cell_m >= 0.001 && c.cell_m <= 0.1)) return InvalidArgument("height grid: cell_m must be in [0.001, 0.1]");
  if (!(c.x_max_m > c.x_min_m && c.y_max_m > c.y_min_m)) return InvalidArgument("height grid: empty extent");
  if ((c.x_max_m - c.x_min_m) / c.cell_m * (c.y_max_m - c.y_min_m) / c.cell_m > 4e6) {
    return InvalidArgument("height grid: more than 4 million cells");
  }
  if (!(c.min_height_m > 0.0 && c.max_height_m > c.min_height_m)) {
    return InvalidArgument("height grid: need 0 < min_height_m < max_height_m");
  }
  if (c.min_points_per_cell < 1 || c.min_cells < 1) return InvalidArgument("height grid: counts must be >= 1");
  if (c.max_link_cells < 1 || c.max_link_cells > 8) return InvalidArgument("height grid: max_link_cells must be in [1, 8]");
  return Status::Ok();
}

void HeightGridSegmenter::Reset() {
  for (int i : touched_) {
    acc_[i] = Acc();
    label_[i] = -1;
  }
  touched_.clear();
  cells_.clear();
}

int HeightGridSegmenter::LinkRadius(int cx, int cy, float h) const {
  if (!(sample_angle_ > 0.0f)) return 1;
  const float cell = static_cast<float>(config_.cell_m);
  const float dx = x0_ + (cx + 0.5f) * cell - cam_[0], dy = y0_ + (cy + 0.5f) * cell - cam_[1], dz = cam_[2] - h;
  const float range = std::sqrt(dx * dx + dy * dy + dz * dz);
  // On a level surface the spacing along the view direction grows as 1 / sin(elevation).
  const float sin_elev = std::max(dz / std::max(range, 1e-6f), 0.2f);
  const float spacing = range * sample_angle_ / sin_elev;
  return std::clamp(static_cast<int>(std::ceil(spacing / cell)), 1, config_.max_link_cells);
}

void HeightGridSegmenter::Segment(std::vector<GridSegment>* out) {
  out->clear();
  comps_.clear();
  const int min_pts = config_.min_points_per_cell;
  const float jump_m = static_cast<float>(config_.split_height_m);
  const float jump_f = static_cast<float>(config_.split_height_fraction);
  auto occupied = [&](int i) { return acc_[i].n >= min_pts; };
  // 1. Components: linked occupied cells (the 8 neighbours, further where sampling is sparse)
  //    whose heights do not jump (a thin phone against a tall can, a container's floor against
  //    its walls).
  for (int seed : touched_) {
    if (!occupied(seed) || label_[seed] != -1) continue;
    const int id = static_cast<int>(comps_.size());
    Comp c;
    c.x0 = c.y0 = 1e9f;
    c.x1 = c.y1 = -1e9f;
    stack_.clear();
    stack_.push_back(seed);
    label_[seed] = id;
    while (!stack_.empty()) {
      const int i = stack_.back();
      stack_.pop_back();
      const float h = acc_[i].h;
      const int cx = i % nx_, cy = i / nx_;
      c.n += 1;
      c.max_h = std::max(c.max_h, h);
      c.x0 = std::min(c.x0, static_cast<float>(cx));
      c.x1 = std::max(c.x1, static_cast<float>(cx));
      c.y0 = std::min(c.y0, static_cast<float>(cy));
      c.y1 = std::max(c.y1, static_cast<float>(cy));
      c.sx += cx;
      c.sy += cy;
      const int r = LinkRadius(cx, cy, h);
      for (int dy = -r; dy <= r; ++dy) {
        for (int dx = -r; dx <= r; ++dx) {
          const int x = cx + dx, y = cy + dy;
          if ((dx == 0 && dy == 0) || x < 0 || y < 0 || x >= nx_ || y >= ny_) continue;
          const int j = y * nx_ + x;
          if (!occupied(j) || label_[j] != -1) continue;
          const float hj = acc_[j].h;
          if (std::abs(hj - h) > std::max(jump_m, jump_f * std::max(hj, h))) continue;
          label_[j] = id;
          stack_.push_back(j);
        }
      }
    }
    c.root = id;
    comps_.push_back(c);
  }
  // 2. A low component inside a much taller one's bounding box is its floor (a container's, or a
  //    tray's): one object again.
  const int k = static_cast<int>(comps_.size());
  for (int b = 0; b < k; ++b) {
    Comp& B = comps_[b];
    if (B.n < config_.min_cells) continue;  // specks stay apart (and are dropped as noise)
    const float bx = static_cast<float>(B.sx / B.n), by = static_cast<float>(B.sy / B.n);
    int best = -1;
    for (int a = 0; a < k; ++a) {
      const Comp& A = comps_[a];
      if (a == b || A.max_h < 2.0f * B.max_h || A.n < config_.min_cells) continue;
      if (bx > A.x0 && bx < A.x1 && by > A.y0 && by < A.y1 && B.x0 >= A.x0 && B.x1 <= A.x1 && B.y0 >= A.y0 &&
          B.y1 <= A.y1 && (best < 0 || A.n > comps_[best].n)) {
        best = a;
      }
    }
    if (best >= 0) B.root = best;
  }
  for (Comp& c : comps_) {
    while (comps_[c.root].root != c.root) c.root = comps_[c.root].root;
  }
  // 3. Cells grouped by object (counting sort), so that each segment's cells are contiguous.
  for (Comp& c : comps_) c.count = 0;
  for (const Comp& c : comps_) comps_[c.root].count += c.n;
  int offset = 0;
  for (Comp& c : comps_) {
    c.first = offset;
    c.fill = offset;
    if (c.root == static_cast<int>(&c - comps_.data())) offset += c.count;
  }
  cells_.resize(offset);
  const float cell = static_cast<float>(config_.cell_m);
  for (Comp& c : comps_) {
    c.points = 0;
    c.border = false;
  }
  for (int i : touched_) {
    if (label_[i] < 0) continue;
    Comp& r = comps_[comps_[label_[i]].root];
    const Acc& a = acc_[i];
    const int cx = i % nx_, cy = i / nx_;
    GridCell& g = cells_[r.fill++];
    g.x_m = x0_ + (cx + 0.5f) * cell;
    g.y_m = y0_ + (cy + 0.5f) * cell;
    g.max_height_m = a.h;
    g.num_points = a.n;
    g.num_colored = a.nc;
    for (int q = 0; q < 3; ++q) g.rgb_sum[q] = a.rgb[q];
    r.points += a.n;
    if (cx == 0 || cy == 0 || cx == nx_ - 1 || cy == ny_ - 1) r.border = true;
  }
  for (int c = 0; c < k; ++c) {
    const Comp& r = comps_[c];
    if (r.root != c || r.count < config_.min_cells) continue;
    GridSegment seg;
    seg.first_cell = r.first;
    seg.num_cells = r.count;
    seg.num_points = r.points;
    seg.max_height_m = r.max_h;
    for (const Comp& m : comps_) {
      if (m.root == c) seg.max_height_m = std::max(seg.max_height_m, m.max_h);
    }
    seg.touches_border = r.border;
    out->push_back(seg);
  }
  std::sort(out->begin(), out->end(), [](const GridSegment& a, const GridSegment& b) { return a.num_cells > b.num_cells; });
}

}  // namespace pathformer
