#include "pathformer/perception/object_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pathformer {
namespace {

constexpr double kPi = 3.14159265358979323846;

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Andrew's monotone chain; pts is sorted in place. hull gets the CCW hull without repeats.
void ConvexHull(std::vector<Eigen::Vector2d>* pts, std::vector<Eigen::Vector2d>* hull) {
  std::sort(pts->begin(), pts->end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  const int n = static_cast<int>(pts->size());
  hull->assign(2 * n, Eigen::Vector2d::Zero());
  int k = 0;
  for (int i = 0; i < n; ++i) {
    while (k >= 2 && Cross((*hull)[k - 2], (*hull)[k - 1], (*pts)[i]) <= 0) --k;
    (*hull)[k++] = (*pts)[i];
  }
  for (int i = n - 2, t = k + 1; i >= 0; --i) {
    while (k >= t && Cross((*hull)[k - 2], (*hull)[k - 1], (*pts)[i]) <= 0) --k;
    (*hull)[k++] = (*pts)[i];
  }
  hull->resize(std::max(k - 1, 1));
}

double WrapHalfPi(double a) {  // to [-pi/2, pi/2)
  while (a >= kPi / 2) a -= kPi;
  while (a < -kPi / 2) a += kPi;
  return a;
}

}  // namespace

Status ObjectFitter::Fit(const GridCell* cells, int n, double cell_m, const TablePlane& plane, ObjectGeometry* out) {
  if (out == nullptr) return InvalidArgument("object fit: null output");
  *out = ObjectGeometry();
  if (cells == nullptr || n < 3) return InvalidArgument("object fit: fewer than 3 cells");
  pts_.clear();
  heights_.clear();
  for (int i = 0; i < n; ++i) {
    pts_.emplace_back(cells[i].x_m, cells[i].y_m);
    heights_.push_back(cells[i].max_height_m);
  }
  std::sort(heights_.begin(), heights_.end());
  const double h = heights_[std::min(n - 1, static_cast<int>(config_.height_quantile * (n - 1) + 0.5))];
  ConvexHull(&pts_, &hull_);
  // Rotating calipers: for each hull edge direction, the bounding rectangle aligned with it.
  double best_area = std::numeric_limits<double>::infinity();
  double best_angle = 0.0, best_w = cell_m, best_l = cell_m, best_span_area = 0.0;
  Eigen::Vector2d best_c(cells[0].x_m, cells[0].y_m);
  const int m = static_cast<int>(hull_.size());
  for (int e = 0; e < std::max(m, 1); ++e) {
    Eigen::Vector2d d = m >= 2 ? (hull_[(e + 1) % m] - hull_[e]) : Eigen::Vector2d(1, 0);
    if (d.norm() < 1e-12) continue;
    d.normalize();
    const Eigen::Vector2d p(-d.y(), d.x());
    double a0 = 1e9, a1 = -1e9, b0 = 1e9, b1 = -1e9;
    for (const Eigen::Vector2d& q : hull_) {
      const double a = q.dot(d), b = q.dot(p);
      a0 = std::min(a0, a);
      a1 = std::max(a1, a);
      b0 = std::min(b0, b);
      b1 = std::max(b1, b);
    }
    // Cell centres span the object minus about one cell: add it back for the extents.
    const double pad = config_.extent_pad_cells * cell_m;
    const double l = std::max(a1 - a0 + pad, cell_m), w = std::max(b1 - b0 + pad, cell_m);
    if (l * w < best_area) {
      best_area = l * w;
      best_angle = std::atan2(d.y(), d.x());
      best_l = l;
      best_w = w;
      best_span_area = (a1 - a0) * (b1 - b0);
      best_c = d * (0.5 * (a0 + a1)) + p * (0.5 * (b0 + b1));
    }
  }
  if (best_w > best_l) {
    std::swap(best_w, best_l);
    best_angle += kPi / 2;
  }
  {
    double area2 = 0.0;  // shoelace, twice the hull's area
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector2d& a = hull_[i];
      const Eigen::Vector2d& b = hull_[(i + 1) % m];
      area2 += a.x() * b.y() - a.y() * b.x();
    }
    out->hull_fill = best_span_area > 1e-12 ? std::min(1.0, 0.5 * std::abs(area2) / best_span_area) : 1.0;
  }
  const double yaw = WrapHalfPi(best_angle);
  const Eigen::Vector2d ax(std::cos(yaw), std::sin(yaw)), ay(-std::sin(yaw), std::cos(yaw));
  out->fill_fraction = std::min(1.0, n * cell_m * cell_m / std::max(best_area, 1e-12));
  // Corner test: an occupied cell near each rectangle corner? The probes sit just inside the
  // outermost cell centres (where a box's corner cells are); a disc leaves them empty.
  {
    const double r = 0.75 * cell_m;
    int corners = 0;
    for (int sx = -1; sx <= 1; sx += 2) {
      for (int sy = -1; sy <= 1; sy += 2) {
        const double pad = config_.extent_pad_cells * cell_m;  // back to the outermost centres
        const Eigen::Vector2d corner = best_c + ax * (0.5 * sx * (best_l - pad) * 0.95) +
                                       ay * (0.5 * sy * (best_w - pad) * 0.95);
        bool hit = false;
        for (int i = 0; i < n && !hit; ++i) {
          hit = std::abs(cells[i].x_m - corner.x()) <= r && std::abs(cells[i].y_m - corner.y()) <= r;
        }
        corners += hit;
      }
    }
    out->corner_fill = corners / 4.0;
  }
  int low = 0;
  for (int i = 0; i < n; ++i) low += cells[i].max_height_m < 0.5 * h;
  out->low_inside_fraction = static_cast<double>(low) / n;

  const double aspect = best_l / std::max(best_w, 1e-9);
  if (out->low_inside_fraction >= config_.container_min_low_fraction && best_w >= config_.container_min_side_m) {
    out->shape = ObjectShape::kContainer;
  } else if (aspect <= config_.cylinder_max_aspect && out->corner_fill <= config_.cylinder_max_corner_fill &&
             out->hull_fill < config_.cylinder_max_hull_fill) {
    out->shape = ObjectShape::kCylinder;
  } else {
    out->shape = ObjectShape::kBox;
  }
  out->rect_centre_m = best_c;
  out->rect_size_m = Eigen::Vector2d(best_l, best_w);
  out->rect_yaw_rad = yaw;
  if (out->shape == ObjectShape::kCylinder) {
    const double dia = 0.5 * (best_l + best_w);
    out->size_m = Eigen::Vector3d(dia, dia, h);
    out->yaw_rad = 0.0;
  } else {
    out->size_m = Eigen::Vector3d(best_l, best_w, h);
    out->yaw_rad = yaw;
  }
  // Centre: half the height above the plane at the footprint centre (along the plane normal).
  const Eigen::Vector3d foot(best_c.x(), best_c.y(), 0.0);
  const double foot_h = plane.normal_base.dot(foot) + plane.offset_m;
  const Eigen::Vector3d on_plane = foot - plane.normal_base * foot_h;
  out->centre_base_m = on_plane + plane.normal_base * (0.5 * h);
  // Colour of the top: the cells near the full height see the top face, the best-lit surface.
  double rgb[3] = {0, 0, 0};
  int nc = 0;
  for (int i = 0; i < n; ++i) {
    if (cells[i].num_colored == 0 || cells[i].max_height_m < config_.color_min_height_fraction * h) continue;
    for (int k = 0; k < 3; ++k) rgb[k] += cells[i].rgb_sum[k];
    nc += cells[i].num_colored;
  }
  if (nc > 0) {
    out->has_color = true;
    for (int k = 0; k < 3; ++k) out->mean_rgb[k] = static_cast<float>(rgb[k] / nc);
  }
  return Status::Ok();
}

}  // namespace pathformer
