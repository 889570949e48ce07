#include "pathformer/perception/tabletop_perception.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

namespace pathformer {
namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

TabletopPerception::TabletopPerception(const Config& config, const ObjectCatalogue& catalogue)
    : config_(config),
      catalogue_(catalogue),
      plane_(config.plane),
      grid_(config.grid),
      fitter_(config.fit),
      classifier_(catalogue, config.classifier),
      occluded_(config.occlusion),
      tracker_(static_cast<int>(catalogue.classes.size()), static_cast<int>(catalogue.colors.size()), config.tracker) {
  for (const ObjectClass& c : catalogue_.classes) {
    max_footprint_m_ = std::max({max_footprint_m_, c.size_max_m[0], c.size_max_m[1]});
  }
  max_footprint_m_ += 0.02;  // measurement error
}

Status TabletopPerception::ValidateConfig(const Config& c) {
  if (c.stride < 1 || c.stride > 16) return InvalidArgument("perception: stride must be in [1, 16]");
  if (!(c.min_range_m > 0.0 && c.max_range_m > c.min_range_m)) return InvalidArgument("perception: bad range");
  if (!(c.min_valid_fraction >= 0.0 && c.min_valid_fraction <= 1.0)) {
    return InvalidArgument("perception: min_valid_fraction must be in [0, 1]");
  }
  Status s = TablePlaneFitter::ValidateConfig(c.plane);
  if (!s.ok()) return s;
  return HeightGridSegmenter::ValidateConfig(c.grid);
}

Status TabletopPerception::Check(const RgbdView& f) const {
  if (f.width < 1 || f.height < 1 || f.width > 4096 || f.height > 4096) {
    return InvalidArgument("perception: image size " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                           " is outside [1, 4096] per side");
  }
  const std::size_t pixels = static_cast<std::size_t>(f.width) * f.height;
  if (f.depth_m == nullptr || f.depth_size == 0) return InvalidArgument("perception: empty depth frame");
  if (f.depth_size != pixels) {
    return InvalidArgument("perception: " + std::to_string(f.depth_size) + " depth values for " +
                           std::to_string(f.width) + "x" + std::to_string(f.height) + " pixels");
  }
  if (f.rgb != nullptr && f.rgb_size != 3 * pixels) {
    return InvalidArgument("perception: colour image of " + std::to_string(f.rgb_size) + " bytes, but " +
                           std::to_string(f.width) + "x" + std::to_string(f.height) + " RGB8 needs " +
                           std::to_string(3 * pixels) + " (colour must be aligned to depth)");
  }
  if (!(std::isfinite(f.fx) && std::isfinite(f.fy) && f.fx > 0 && f.fy > 0 && std::isfinite(f.cx) &&
        std::isfinite(f.cy))) {
    return InvalidArgument("perception: intrinsics must be finite with fx, fy > 0");
  }
  if (!f.T_base_camera.matrix().allFinite()) return InvalidArgument("perception: T_base_camera is not finite");
  const Eigen::Matrix3d R = f.T_base_camera.linear();
  if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || R.determinant() < 0.0) {
    return InvalidArgument("perception: T_base_camera rotation is not orthonormal");
  }
  return Status::Ok();
}

Visibility TabletopPerception::VisibleFrom(const RgbdView& f, const Eigen::Vector3d& p_base) const {
  const Eigen::Vector3d p = f.T_base_camera.inverse() * p_base;
  if (p.z() <= config_.min_range_m) return Visibility::kOutOfView;
  const double u = f.fx * p.x() / p.z() + f.cx, v = f.fy * p.y() / p.z() + f.cy;
  const int ui = static_cast<int>(std::lround(u)), vi = static_cast<int>(std::lround(v));
  if (ui < 1 || vi < 1 || ui >= f.width - 1 || vi >= f.height - 1) return Visibility::kOutOfView;
  // The nearest valid return around the pixel: a surface well in front hides the spot.
  float nearest = 1e9f;
  for (int dv = -1; dv <= 1; ++dv) {
    for (int du = -1; du <= 1; ++du) {
      const float d = f.depth_m[static_cast<std::size_t>(vi + dv) * f.width + (ui + du)];
      if (std::isfinite(d) && d > 0.0f && d < nearest) nearest = d;
    }
  }
  if (nearest > 1e8f) return Visibility::kOccluded;  // no return there: cannot tell, keep it
  return nearest < p.z() - config_.occlusion_margin_m ? Visibility::kOccluded : Visibility::kVisible;
}

Status TabletopPerception::Process(const RgbdView& f, PerceptionFrame* out) {
  if (out == nullptr) return InvalidArgument("perception: null output");
  out->objects.clear();
  out->timings = PerceptionTimings();
  out->num_valid_points = 0;
  out->num_robot_points = 0;
  Status s = ValidateConfig(config_);
  if (!s.ok()) return s;
  s = Check(f);
  if (!s.ok()) return s;
  const auto t0 = std::chrono::steady_clock::now();
  // 1. Back-projection of the sampled pixels with a return in range.
  points_.clear();
  pixel_.clear();
  const Eigen::Matrix3f R = f.T_base_camera.linear().cast<float>();
  const Eigen::Vector3f t = f.T_base_camera.translation().cast<float>();
  const float ifx = static_cast<float>(1.0 / f.fx), ify = static_cast<float>(1.0 / f.fy);
  const float cx = static_cast<float>(f.cx), cy = static_cast<float>(f.cy);
  const float zmin = static_cast<float>(config_.min_range_m), zmax = static_cast<float>(config_.max_range_m);
  const int st = config_.stride;
  const RobotSelfFilter* self = f.self_filter != nullptr && f.self_filter->has_joints() ? f.self_filter : nullptr;
  int sampled = 0, robot = 0;
  for (int v = 0; v < f.height; v += st) {
    const float yv = (v - cy) * ify;
    const float* row = f.depth_m + static_cast<std::size_t>(v) * f.width;
    for (int u = 0; u < f.width; u += st) {
      ++sampled;
      const float z = row[u];
      if (!(z >= zmin && z <= zmax)) continue;  // also NaN
      const Eigen::Vector3f pc((u - cx) * ifx * z, yv * z, z);
      const Eigen::Vector3f pb = R * pc + t;
      if (self != nullptr && self->Contains(pb)) {
        ++robot;
        continue;
      }
      points_.push_back(pb);
      pixel_.push_back(v * f.width + u);
    }
  }
  out->num_valid_points = static_cast<int>(points_.size());
  out->num_robot_points = robot;
  out->timings.points_ms = MsSince(t0);
  if (points_.size() < config_.min_valid_fraction * sampled || points_.size() < 3) {
    return InvalidArgument("perception: empty frame: " + std::to_string(points_.size()) + " of " +
                           std::to_string(sampled) + " sampled pixels have a valid depth");
  }
  // 2. The table.
  auto t1 = std::chrono::steady_clock::now();
  s = plane_.Fit(points_, &out->plane);
  out->timings.plane_ms = MsSince(t1);
  if (!s.ok()) return NotFound("perception: no table in view (" + s.message() + ")");
  // 3. Height grid and its components.
  t1 = std::chrono::steady_clock::now();
  grid_.Reset();
  {
    // The grid's heights are above the plane, so is the camera's for the sample spacing.
    const Eigen::Vector3f cam = f.T_base_camera.translation().cast<float>();
    grid_.SetSampling(cam.x(), cam.y(), static_cast<float>(out->plane.HeightOf(cam)),
                      config_.sparse_linking ? static_cast<float>(st / std::min(f.fx, f.fy)) : 0.0f);
  }
  const TablePlane& pl = out->plane;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const Eigen::Vector3f& p = points_[i];
    const float h = static_cast<float>(pl.HeightOf(p));
    grid_.Add(p.x(), p.y(), h, f.rgb != nullptr ? f.rgb + 3 * static_cast<std::size_t>(pixel_[i]) : nullptr);
  }
  grid_.Segment(&segments_);
  out->timings.segment_ms = MsSince(t1);
  // 4. Geometry, label and colour per segment.
  t1 = std::chrono::steady_clock::now();
  const std::vector<GridCell>& cells = grid_.cells();
  DepthImageView image;
  image.width = f.width;
  image.height = f.height;
  image.fx = f.fx;
  image.fy = f.fy;
  image.cx = f.cx;
  image.cy = f.cy;
  image.T_camera_base = f.T_base_camera.inverse();
  image.depth_m = f.depth_m;
  pieces_.clear();
  for (int si = 0; si < static_cast<int>(segments_.size()); ++si) {
    const GridSegment& seg = segments_[si];
    if (seg.touches_border) continue;  // may be cut off: its box would be wrong
    Piece piece;
    piece.segment = si;
    if (!fitter_.Fit(cells.data() + seg.first_cell, seg.num_cells, grid_.cell_m(), pl, &piece.geometry).ok()) continue;
    if (config_.partial_views) piece.geometry.open_sides = occluded_.OpenSides(image, pl, piece.geometry);
    piece.root = static_cast<int>(pieces_.size());
    pieces_.push_back(piece);
  }
  // Pieces of one object that something in front splits (open sides facing a hidden gap) are
  // fitted as one, if the whole is no larger than the catalogue's largest object.
  const int np = static_cast<int>(pieces_.size());
  for (int i = 0; config_.partial_views && i < np; ++i) {
    for (int j = i + 1; j < np; ++j) {
      Piece& a = pieces_[i];
      Piece& b = pieces_[j];
      if (a.root != i || b.root != j) continue;  // one merge per piece: pairs, not chains
      if (!occluded_.SameObjectBehind(image, pl, a.geometry, b.geometry)) continue;
      const GridSegment& sa = segments_[a.segment];
      const GridSegment& sb = segments_[b.segment];
      merged_cells_.assign(cells.begin() + sa.first_cell, cells.begin() + sa.first_cell + sa.num_cells);
      merged_cells_.insert(merged_cells_.end(), cells.begin() + sb.first_cell, cells.begin() + sb.first_cell + sb.num_cells);
      ObjectGeometry g;
      if (!fitter_.Fit(merged_cells_.data(), static_cast<int>(merged_cells_.size()), grid_.cell_m(), pl, &g).ok()) continue;
      if (g.size_m.x() > max_footprint_m_) continue;
      g.open_sides = occluded_.OpenSides(image, pl, g);
      a.geometry = g;
      b.root = i;
      break;  // a's cells are now two segments': it takes no third
    }
  }
  for (const Piece& piece : pieces_) {
    if (piece.root != static_cast<int>(&piece - pieces_.data())) continue;  // merged into another
    FrameObject o;
    o.geometry = piece.geometry;
    o.label = classifier_.Classify(o.geometry);
    if (o.geometry.open_sides != 0 && o.label.class_index >= 0) {
      const ObjectClass& c = catalogue_.classes[o.label.class_index];
      if (c.shape == ObjectShape::kBox && o.geometry.shape == ObjectShape::kCylinder) {
        // A box's piece that looked round: its rectangle's axes, and the sides open along them.
        OccludedExtent::AsBox(&o.geometry);
        o.geometry.open_sides = occluded_.OpenSides(image, pl, o.geometry);
      }
      OccludedExtent::Complete(c, &o.geometry);
    }
    out->objects.push_back(o);
  }
  out->timings.fit_ms = MsSince(t1);
  // 5. Tracking.
  t1 = std::chrono::steady_clock::now();
  tracker_.Update(out->objects, f.utime, [&](const Eigen::Vector3d& p) { return VisibleFrom(f, p); });
  out->timings.track_ms = MsSince(t1);
  out->timings.total_ms = MsSince(t0);
  return Status::Ok();
}

}  // namespace pathformer
