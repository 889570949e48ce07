// One depth image from a pinhole camera, plus where the camera was when it was taken.
//
// Conventions: the image is row-major, pixel (u, v) = (column, row), (0, 0) top-left. The camera
// frame is the optical frame (x right, y down, z forward); a depth value is the z coordinate of
// the surface point in that frame (not the Euclidean range). T_base_camera maps camera-frame
// points into the robot base frame: p_base = T_base_camera * p_camera.
#pragma once

#include <cstddef>
#include <cstdint>

#include <Eigen/Geometry>

#include "pathformer/common/status.h"

namespace pathformer {

enum class DepthEncoding {
  kUint16Millimetres,  // 0 = no return; LSB = 1 mm (the usual RGB-D driver output)
  kFloat32Metres,      // 0, NaN = no return; +inf = beyond the sensor range
};

// Bytes per pixel of an encoding (2 or 4).
std::size_t DepthBytesPerPixel(DepthEncoding encoding);
const char* DepthEncodingName(DepthEncoding encoding);

struct PinholeIntrinsics {
  int width = 0;   // pixels
  int height = 0;  // pixels
  double fx = 0.0, fy = 0.0;  // focal lengths, pixels
  double cx = 0.0, cy = 0.0;  // principal point, pixels
};

// A non-owning view of a depth buffer: the caller keeps `data` alive for the duration of any call
// that takes the frame (so an LCM message's byte vector can be used without a copy). `data` need
// not be aligned to the pixel type.
struct DepthFrame {
  static constexpr int kMaxDimension = 4096;  // sanity cap on width and height, pixels

  PinholeIntrinsics intrinsics;
  DepthEncoding encoding = DepthEncoding::kUint16Millimetres;
  const std::uint8_t* data = nullptr;  // width * height * DepthBytesPerPixel(encoding) bytes
  std::size_t size_bytes = 0;
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  std::int64_t utime = 0;  // capture time, microseconds
};

// Ok for usable intrinsics: 1 <= width, height <= DepthFrame::kMaxDimension, fx, fy finite and
// positive, cx, cy finite.
Status ValidateIntrinsics(const PinholeIntrinsics& intrinsics);

// Ok for a usable rigid transform: finite entries, rotation orthonormal with det +1 (1e-6).
Status ValidatePose(const Eigen::Isometry3d& T, const char* name);

// Ok when the frame can be processed: valid intrinsics, a known encoding, a non-null buffer of
// exactly width * height * bytes-per-pixel bytes, a valid T_base_camera.
Status ValidateDepthFrame(const DepthFrame& frame);

}  // namespace pathformer
