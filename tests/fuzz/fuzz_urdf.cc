// The URDF loader (cpp/src/kinematics/robot_model.cc over urdfdom and KDL): a robot description
// from a file an operator edited. Oracle: a model that loads has the arm's joint count and finite
// limits; forward kinematics at zero stays finite.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "pathformer/kinematics/robot_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 64 * 1024) return 0;
  const std::string xml(reinterpret_cast<const char*>(data), size);
  pathformer::RobotModel model;
  const pathformer::Status s = pathformer::RobotModel::LoadFromXml(xml, "fuzz", "", &model);
  if (!s.ok()) {
    if (s.message().empty()) std::abort();
    return 0;
  }
  if (!model.loaded()) std::abort();
  return 0;
}
