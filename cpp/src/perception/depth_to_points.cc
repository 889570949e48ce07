#include "pathformer/perception/depth_to_points.h"

#include <cmath>
#include <string>

namespace pathformer {

Status DepthToPoints::ValidateConfig(const Config& c) {
  if (!std::isfinite(c.min_range_m) || !std::isfinite(c.max_range_m) || c.min_range_m < 0.0 ||
      c.max_range_m <= c.min_range_m) {
    return InvalidArgument("DepthToPoints: need 0 <= min_range_m < max_range_m (finite), got " +
                           std::to_string(c.min_range_m) + ", " + std::to_string(c.max_range_m));
  }
  if (c.stride < 1) return InvalidArgument("DepthToPoints: stride must be >= 1");
  return Status::Ok();
}

void DepthToPoints::UpdateRayTables(const PinholeIntrinsics& k) {
  const PinholeIntrinsics& c = cached_intrinsics_;
  if (cached_stride_ == config_.stride && c.width == k.width && c.height == k.height &&
      c.fx == k.fx && c.fy == k.fy && c.cx == k.cx && c.cy == k.cy) {
    return;
  }
  const int s = config_.stride;
  ray_x_.clear();
  ray_y_.clear();
  for (int u = 0; u < k.width; u += s) ray_x_.push_back(static_cast<float>((u - k.cx) / k.fx));
  for (int v = 0; v < k.height; v += s) ray_y_.push_back(static_cast<float>((v - k.cy) / k.fy));
  const std::size_t max_points = ray_x_.size() * ray_y_.size();
  out_.points_camera.reserve(max_points);
  out_.points_base.reserve(max_points);
  out_.free_ends_base.reserve(max_points);
  cached_intrinsics_ = k;
  cached_stride_ = s;
}

Status DepthToPoints::Prepare(const DepthFrame& frame) {
  out_.points_camera.clear();
  out_.points_base.clear();
  out_.free_ends_base.clear();
  out_.num_sampled = 0;
  out_.num_dropped = 0;
  if (Status s = ValidateConfig(config_); !s.ok()) return s;
  if (Status s = ValidateDepthFrame(frame); !s.ok()) return s;
  UpdateRayTables(frame.intrinsics);
  out_.origin_base = frame.T_base_camera.translation();
  return Status::Ok();
}

Status DepthToPoints::Process(const DepthFrame& frame) {
  return Visit(
      frame,
      [this](const Eigen::Vector3f& p_camera, const Eigen::Vector3f& p_base) {
        out_.points_camera.push_back(p_camera);
        out_.points_base.push_back(p_base);
      },
      [this](const Eigen::Vector3f& p_base) { out_.free_ends_base.push_back(p_base); });
}

}  // namespace pathformer
