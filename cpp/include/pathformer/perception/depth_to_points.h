// Back-projection of a depth image into 3D points (camera and base frame), the first stage of
// the perception pipeline (DepthFrame -> DepthToPoints -> OccupancyMap -> LatticeOccupancy).
//
// Every `stride`-th pixel in u and v is sampled. A sampled pixel is one of:
//   - a return: finite depth in [min_range_m, max_range_m] -> a point (an obstacle surface);
//   - beyond range: depth > max_range_m (or +inf) -> optionally a free ray, i.e. the point on the
//     pixel's ray at depth max_range_m: the space up to it is known free, its end is not a hit;
//   - no return: 0 or NaN -> dropped, or a free ray when `no_return_is_free` (only for sensors
//     that report 0 for "nothing in range", never for "could not measure");
//   - too close: depth in (0, min_range_m) -> dropped (usually the sensor's blind zone).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pathformer/common/status.h"
#include "pathformer/perception/depth_frame.h"

namespace pathformer {

// The output of one frame. Vectors keep their capacity between frames (no per-frame allocation
// once the largest frame has been seen).
struct DepthPoints {
  std::vector<Eigen::Vector3f> points_camera;  // returns, camera optical frame, metres
  std::vector<Eigen::Vector3f> points_base;    // the same returns, base frame, metres
  std::vector<Eigen::Vector3f> free_ends_base; // ends of free rays (depth = max_range_m), base frame
  Eigen::Vector3d origin_base = Eigen::Vector3d::Zero();  // camera centre, base frame, metres
  int num_sampled = 0;  // pixels looked at (after the stride)
  int num_dropped = 0;  // sampled pixels that gave neither a point nor a free ray
};

class DepthToPoints {
 public:
  struct Config {
    double min_range_m = 0.10;  // depth (z) below this is dropped
    double max_range_m = 2.00;  // depth (z) above this is not a return
    int stride = 1;             // pixel subsampling in u and v, >= 1
    bool free_rays_beyond_range = true;  // depth > max_range_m -> free ray to max_range_m
    bool no_return_is_free = false;      // 0 / NaN -> free ray to max_range_m
  };

  DepthToPoints() : DepthToPoints(Config{}) {}
  explicit DepthToPoints(const Config& config) : config_(config) {}

  static Status ValidateConfig(const Config& config);

  // Back-projects `frame` into points(). On error points() is left empty (never stale).
  Status Process(const DepthFrame& frame);

  // The same pass without storing the points: for each sampled pixel in order,
  // on_return(p_camera, p_base) for a return, on_free_end(p_base) for a free ray's end (metres);
  // points() then holds origin_base and the counts only. For a consumer that reads each point
  // once (OccupancyMap): writing and re-reading ~300k points costs 1-2 ms of a 640x480 frame.
  // Nothing is visited when the config or the frame is invalid.
  template <typename OnReturn, typename OnFreeEnd>
  Status Visit(const DepthFrame& frame, OnReturn&& on_return, OnFreeEnd&& on_free_end);

  const DepthPoints& points() const { return out_; }
  const Config& config() const { return config_; }

 private:
  // Clears points(), validates, caches the ray tables and sets origin_base.
  Status Prepare(const DepthFrame& frame);
  template <typename ReadMetres, typename OnReturn, typename OnFreeEnd>
  void BackProject(const cv::Mat& depth, const Eigen::Isometry3d& T_base_camera, ReadMetres read,
                   OnReturn& on_return, OnFreeEnd& on_free_end);
  void UpdateRayTables(const PinholeIntrinsics& intrinsics);

  Config config_;
  DepthPoints out_;
  // (u - cx) / fx for the sampled columns and (v - cy) / fy for the sampled rows, cached until
  // the intrinsics or the stride change.
  std::vector<float> ray_x_, ray_y_;
  PinholeIntrinsics cached_intrinsics_;
  int cached_stride_ = 0;
};

template <typename ReadMetres, typename OnReturn, typename OnFreeEnd>
void DepthToPoints::BackProject(const cv::Mat& depth, const Eigen::Isometry3d& T_base_camera,
                                ReadMetres read, OnReturn& on_return, OnFreeEnd& on_free_end) {
  const Eigen::Matrix3f R = T_base_camera.linear().cast<float>();
  const Eigen::Vector3f t = T_base_camera.translation().cast<float>();
  const float min_m = static_cast<float>(config_.min_range_m);
  const float max_m = static_cast<float>(config_.max_range_m);
  const bool beyond_free = config_.free_rays_beyond_range;
  const bool none_free = config_.no_return_is_free;
  const int s = config_.stride;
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
        on_return(p_camera, Eigen::Vector3f(R * p_camera + t));
      } else if ((d > max_m && beyond_free) || ((d == 0.0f || std::isnan(d)) && none_free)) {
        on_free_end(Eigen::Vector3f(R * Eigen::Vector3f(rx * max_m, ry * max_m, max_m) + t));
      } else {
        ++dropped;
      }
    }
  }
  out_.num_sampled = static_cast<int>(ray_x_.size() * ray_y_.size());
  out_.num_dropped = dropped;
}

template <typename OnReturn, typename OnFreeEnd>
Status DepthToPoints::Visit(const DepthFrame& frame, OnReturn&& on_return, OnFreeEnd&& on_free_end) {
  if (Status s = Prepare(frame); !s.ok()) return s;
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
    }, on_return, on_free_end);
  } else {
    const cv::Mat depth(h, w, CV_32FC1, data);
    BackProject(depth, frame.T_base_camera, [](const std::uint8_t* p) {
      float m;
      std::memcpy(&m, p, sizeof(m));
      return m;
    }, on_return, on_free_end);
  }
  return Status::Ok();
}

}  // namespace pathformer
