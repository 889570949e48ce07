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

#include <cstdint>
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
  std::vector<Eigen::Vector3f> points_camera;  // returns, camera optical frame, metres (if kept)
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
    // Also keep the returns in the camera frame (points_camera). The map needs only the base
    // frame; writing a second 12-byte point per pixel costs ~1 ms of a 640x480 frame.
    bool camera_points = true;
  };

  DepthToPoints() : DepthToPoints(Config{}) {}
  explicit DepthToPoints(const Config& config) : config_(config) {}

  static Status ValidateConfig(const Config& config);

  // Back-projects `frame` into points(). On error points() is left empty (never stale).
  Status Process(const DepthFrame& frame);

  const DepthPoints& points() const { return out_; }
  const Config& config() const { return config_; }

 private:
  template <typename ReadMetres>
  void BackProject(const cv::Mat& depth, const Eigen::Isometry3d& T_base_camera, ReadMetres read);
  void UpdateRayTables(const PinholeIntrinsics& intrinsics);

  Config config_;
  DepthPoints out_;
  // (u - cx) / fx for the sampled columns and (v - cy) / fy for the sampled rows, cached until
  // the intrinsics or the stride change.
  std::vector<float> ray_x_, ray_y_;
  PinholeIntrinsics cached_intrinsics_;
  int cached_stride_ = 0;
};

}  // namespace pathformer
