#include "pathformer/perception/synthetic_depth.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace pathformer {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Ray parameter of the entry into an axis-aligned box (slab method), +inf when missed.
double HitBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const SyntheticBox& b) {
  double t_near = 0.0, t_far = kInf;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (o[a] < b.min_base_m[a] || o[a] > b.max_base_m[a]) return kInf;
      continue;
    }
    double t0 = (b.min_base_m[a] - o[a]) / d[a];
    double t1 = (b.max_base_m[a] - o[a]) / d[a];
    if (t0 > t1) std::swap(t0, t1);
    t_near = std::max(t_near, t0);
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return kInf;
  }
  return t_near > 0.0 ? t_near : kInf;
}

}  // namespace

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye_base, const Eigen::Vector3d& target_base) {
  const Eigen::Vector3d z = (target_base - eye_base).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();  // image right
  const Eigen::Vector3d y = z.cross(x);                                      // image down
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye_base;
  return T;
}

PinholeIntrinsics MakeIntrinsics(int width, int height, double horizontal_fov_rad) {
  PinholeIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = k.fy = 0.5 * width / std::tan(0.5 * horizontal_fov_rad);
  k.cx = 0.5 * (width - 1);
  k.cy = 0.5 * (height - 1);
  return k;
}

double RenderPixelDepth(const SyntheticScene& scene, const PinholeIntrinsics& k,
                        const Eigen::Isometry3d& T_base_camera, double u, double v) {
  // With d_camera = ((u - cx) / fx, (v - cy) / fy, 1) the ray parameter is the z-depth.
  const Eigen::Vector3d d_camera((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
  const Eigen::Vector3d d = T_base_camera.linear() * d_camera;
  const Eigen::Vector3d o = T_base_camera.translation();
  double best = kInf;
  if (std::abs(d.z()) > 1e-15) {
    const double t = (scene.table_z_m - o.z()) / d.z();
    if (t > 0.0) {
      const Eigen::Vector3d p = o + t * d;
      if (p.x() >= scene.table_min_xy_m.x() && p.x() <= scene.table_max_xy_m.x() &&
          p.y() >= scene.table_min_xy_m.y() && p.y() <= scene.table_max_xy_m.y()) {
        best = t;
      }
    }
  }
  for (const SyntheticBox& b : scene.boxes) best = std::min(best, HitBox(o, d, b));
  return best;
}

Status RenderDepth(const SyntheticScene& scene, const PinholeIntrinsics& k,
                   const Eigen::Isometry3d& T_base_camera, DepthEncoding encoding,
                   std::vector<std::uint8_t>* buffer, DepthFrame* frame) {
  if (buffer == nullptr || frame == nullptr) return InvalidArgument("RenderDepth: null output");
  if (Status s = ValidateIntrinsics(k); !s.ok()) return s;
  if (Status s = ValidatePose(T_base_camera, "T_base_camera"); !s.ok()) return s;
  const std::size_t bpp = DepthBytesPerPixel(encoding);
  buffer->resize(static_cast<std::size_t>(k.width) * k.height * bpp);
  std::uint8_t* out = buffer->data();
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u, out += bpp) {
      const double d = RenderPixelDepth(scene, k, T_base_camera, u, v);
      if (encoding == DepthEncoding::kFloat32Metres) {
        const float f = static_cast<float>(d);
        std::memcpy(out, &f, sizeof(f));
      } else {
        const double mm = std::round(d * 1000.0);
        const std::uint16_t m = (std::isfinite(mm) && mm <= 65535.0) ? static_cast<std::uint16_t>(mm) : 0;
        std::memcpy(out, &m, sizeof(m));
      }
    }
  }
  frame->intrinsics = k;
  frame->encoding = encoding;
  frame->data = buffer->data();
  frame->size_bytes = buffer->size();
  frame->T_base_camera = T_base_camera;
  return Status::Ok();
}

}  // namespace pathformer
