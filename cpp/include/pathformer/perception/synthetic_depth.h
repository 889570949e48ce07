// A tiny ray-casting depth renderer for tests and benchmarks: axis-aligned boxes standing on a
// rectangular table, seen by a pinhole camera. Exact (no noise), so tests can predict which
// lattice cells a box covers.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pathformer/common/status.h"
#include "pathformer/perception/depth_frame.h"

namespace pathformer {

struct SyntheticBox {
  Eigen::Vector3d min_base_m;  // lower corner, base frame
  Eigen::Vector3d max_base_m;  // upper corner, base frame
};

struct SyntheticScene {
  double table_z_m = 0.0;
  Eigen::Vector2d table_min_xy_m{-1.0, -1.0};  // table top rectangle (nothing outside it)
  Eigen::Vector2d table_max_xy_m{1.0, 1.0};
  std::vector<SyntheticBox> boxes;
};

// Camera optical frame (z forward, x right, y down) at `eye_base`, looking at `target_base`,
// with the image "up" as close to +z base as possible. Eye and target must differ and the view
// direction must not be vertical.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye_base, const Eigen::Vector3d& target_base);

// Intrinsics with the principal point at the image centre and the given horizontal field of view.
PinholeIntrinsics MakeIntrinsics(int width, int height, double horizontal_fov_rad);

// Z-depth (metres) of the nearest surface along pixel (u, v), or +inf when the ray hits nothing.
double RenderPixelDepth(const SyntheticScene& scene, const PinholeIntrinsics& intrinsics,
                        const Eigen::Isometry3d& T_base_camera, double u, double v);

// Renders the whole image into `buffer` (resized) and returns a frame viewing it. No hit is
// +inf (float32) or 0 (uint16, also for depths beyond 65.535 m).
Status RenderDepth(const SyntheticScene& scene, const PinholeIntrinsics& intrinsics,
                   const Eigen::Isometry3d& T_base_camera, DepthEncoding encoding,
                   std::vector<std::uint8_t>* buffer, DepthFrame* frame);

}  // namespace pathformer
