// The camera extrinsics YAML (cpp/src/perception/extrinsics.cc). Oracle: an accepted transform is
// finite and rigid (orthonormal rotation), whatever the text said.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "pathformer/perception/extrinsics.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const pathformer::Status s = pathformer::ParseExtrinsicsYaml(text, &T);
  if (!s.ok()) {
    if (s.message().empty()) std::abort();
    return 0;
  }
  if (!T.matrix().allFinite()) std::abort();
  const Eigen::Matrix3d R = T.linear();
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6) std::abort();
  return 0;
}
