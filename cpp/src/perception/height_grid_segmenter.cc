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

void HeightGridSegmenter::Segment(std::vector<GridSegment>* out) {
  out->clear();
  scratch_.clear();
  const int min_pts = config_.min_points_per_cell;
  auto occupied = [&](int i) { return acc_[i].n >= min_pts && label_[i] == -1; };
  const float cell = static_cast<float>(config_.cell_m);
  for (int seed : touched_) {
    if (!occupied(seed)) continue;
    GridSegment seg;
    seg.first_cell = static_cast<int>(cells_.size());
    const int id = static_cast<int>(scratch_.size());
    stack_.clear();
    stack_.push_back(seed);
    label_[seed] = id;
    while (!stack_.empty()) {
      const int i = stack_.back();
      stack_.pop_back();
      const Acc& a = acc_[i];
      const int cx = i % nx_, cy = i / nx_;
      GridCell g;
      g.x_m = x0_ + (cx + 0.5f) * cell;
      g.y_m = y0_ + (cy + 0.5f) * cell;
      g.max_height_m = a.h;
      g.num_points = a.n;
      g.num_colored = a.nc;
      for (int k = 0; k < 3; ++k) g.rgb_sum[k] = a.rgb[k];
      cells_.push_back(g);
      seg.num_points += a.n;
      seg.max_height_m = std::max(seg.max_height_m, a.h);
      if (cx == 0 || cy == 0 || cx == nx_ - 1 || cy == ny_ - 1) seg.touches_border = true;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = cx + dx, y = cy + dy;
          if ((dx == 0 && dy == 0) || x < 0 || y < 0 || x >= nx_ || y >= ny_) continue;
          const int j = y * nx_ + x;
          if (occupied(j)) {
            label_[j] = id;
            stack_.push_back(j);
          }
        }
      }
    }
    seg.num_cells = static_cast<int>(cells_.size()) - seg.first_cell;
    scratch_.push_back(seg);
  }
  for (const GridSegment& s : scratch_) {
    if (s.num_cells >= config_.min_cells) out->push_back(s);
  }
  std::sort(out->begin(), out->end(), [](const GridSegment& a, const GridSegment& b) { return a.num_cells > b.num_cells; });
}

}  // namespace pathformer
