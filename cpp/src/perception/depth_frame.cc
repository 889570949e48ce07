#include "pathformer/perception/depth_frame.h"

#include <cmath>
#include <string>

namespace pathformer {

std::size_t DepthBytesPerPixel(DepthEncoding encoding) {
  switch (encoding) {
    case DepthEncoding::kUint16Millimetres: return 2;
    case DepthEncoding::kFloat32Metres: return 4;
  }
  return 0;
}

const char* DepthEncodingName(DepthEncoding encoding) {
  switch (encoding) {
    case DepthEncoding::kUint16Millimetres: return "uint16_mm";
    case DepthEncoding::kFloat32Metres: return "float32_m";
  }
  return "unknown";
}

Status ValidateIntrinsics(const PinholeIntrinsics& k) {
  if (k.width < 1 || k.height < 1 || k.width > DepthFrame::kMaxDimension ||
      k.height > DepthFrame::kMaxDimension) {
    return InvalidArgument("depth image size " + std::to_string(k.width) + "x" +
                           std::to_string(k.height) + " outside [1, " +
                           std::to_string(DepthFrame::kMaxDimension) + "] per side");
  }
  if (!std::isfinite(k.fx) || !std::isfinite(k.fy) || k.fx <= 0.0 || k.fy <= 0.0) {
    return InvalidArgument("focal lengths must be finite and positive, got fx=" +
                           std::to_string(k.fx) + " fy=" + std::to_string(k.fy));
  }
  if (!std::isfinite(k.cx) || !std::isfinite(k.cy)) {
    return InvalidArgument("principal point must be finite, got cx=" + std::to_string(k.cx) +
                           " cy=" + std::to_string(k.cy));
  }
  return Status::Ok();
}

Status ValidatePose(const Eigen::Isometry3d& T, const char* name) {
  if (!T.matrix().allFinite()) return InvalidArgument(std::string(name) + " has non-finite entries");
  const Eigen::Matrix3d R = T.linear();
  const double orth_err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth_err > 1e-6 || R.determinant() < 0.0) {
    return InvalidArgument(std::string(name) + " rotation is not orthonormal (|R^T R - I| = " +
                           std::to_string(orth_err) + ")");
  }
  return Status::Ok();
}

Status ValidateDepthFrame(const DepthFrame& frame) {
  if (Status s = ValidateIntrinsics(frame.intrinsics); !s.ok()) return s;
  const std::size_t bpp = DepthBytesPerPixel(frame.encoding);
  if (bpp == 0) return InvalidArgument("unknown depth encoding");
  if (frame.data == nullptr) return InvalidArgument("depth frame has no data");
  const std::size_t expected = static_cast<std::size_t>(frame.intrinsics.width) *
                               static_cast<std::size_t>(frame.intrinsics.height) * bpp;
  if (frame.size_bytes != expected) {
    return InvalidArgument("depth buffer has " + std::to_string(frame.size_bytes) +
                           " bytes, expected " + std::to_string(expected) + " for " +
                           std::to_string(frame.intrinsics.width) + "x" +
                           std::to_string(frame.intrinsics.height) + " " +
                           DepthEncodingName(frame.encoding));
  }
  return ValidatePose(frame.T_base_camera, "T_base_camera");
}

}  // namespace pathformer
