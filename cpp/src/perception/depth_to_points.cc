#include "pathformer/perception/depth_to_points.h"

#include <cmath>
#include <cstring>
#include <limits>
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
  if (config_.camera_points) out_.points_camera.reserve(max_points);
  out_.points_base.reserve(max_points);
  out_.free_ends_base.reserve(max_points);
  cached_intrinsics_ = k;
  cached_stride_ = s;
}

template <typename ReadMetres>
void DepthToPoints::BackProject(const cv::Mat& depth, const Eigen::Isometry3d& T_base_camera,
                                ReadMetres read) {
  const Eigen::Matrix3f R = T_base_camera.linear().cast<float>();
  const Eigen::Vector3f t = T_base_camera.translation().cast<float>();
  const float min_m = static_cast<float>(config_.min_range_m);
  const float max_m = static_cast<float>(config_.max_range_m);
  const bool beyond_free = config_.free_rays_beyond_range;
  const bool none_free = config_.no_return_is_free;
  const int s = config_.stride;
  const bool keep_camera = config_.camera_points;
  const std::size_t bpp = depth.elemSize();
  int dropped = 0;
  for (std::size_t j = 0; j < ray_y_.size(); ++j) {
    const std::uint8_t* row = depth.ptr<std::uint8_t>(static_cast<int>(j) * s);
    const float ry = ray_y_[j];
    for (std::size_t i = 0; i < ray_x_.size(); ++i) {
      const float d = read(row + i * s * bpp);
      const float rx = ray_x_[i];
      if (d >= min_m && d <= max_m) {  // false for NaN
        const Eigen::Vector3f p_camera(rx * d, ry * d, d);
        if (keep_camera) out_.points_camera.push_back(p_camera);
        out_.points_base.push_back(R * p_camera + t);
      } else if ((d > max_m && beyond_free) || ((d == 0.0f || std::isnan(d)) && none_free)) {
        out_.free_ends_base.push_back(R * Eigen::Vector3f(rx * max_m, ry * max_m, max_m) + t);
      } else {
        ++dropped;
      }
    }
  }
  out_.num_sampled = static_cast<int>(ray_x_.size() * ray_y_.size());
  out_.num_dropped = dropped;
}

Status DepthToPoints::Process(const DepthFrame& frame) {
  out_.points_camera.clear();
  out_.points_base.clear();
  out_.free_ends_base.clear();
  out_.num_sampled = 0;
  out_.num_dropped = 0;
  if (Status s = ValidateConfig(config_); !s.ok()) return s;
  if (Status s = ValidateDepthFrame(frame); !s.ok()) return s;
  UpdateRayTables(frame.intrinsics);
  out_.origin_base = frame.T_base_camera.translation();

  const int w = frame.intrinsics.width, h = frame.intrinsics.height;
  // A view of the caller's buffer (no copy); cv::Mat only reads through it here. Pixels are read
  // with memcpy because the buffer need not be aligned to the pixel type.
  void* data = const_cast<std::uint8_t*>(frame.data);
  if (frame.encoding == DepthEncoding::kUint16Millimetres) {
    const cv::Mat depth(h, w, CV_16UC1, data);
    BackProject(depth, frame.T_base_camera, [](const std::uint8_t* p) {
      std::uint16_t mm;
      std::memcpy(&mm, p, sizeof(mm));
      return static_cast<float>(mm) * 0.001f;
    });
  } else {
    const cv::Mat depth(h, w, CV_32FC1, data);
    BackProject(depth, frame.T_base_camera, [](const std::uint8_t* p) {
      float m;
      std::memcpy(&m, p, sizeof(m));
      return m;
    });
  }
  return Status::Ok();
}

}  // namespace pathformer
