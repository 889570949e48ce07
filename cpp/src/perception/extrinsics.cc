#include "pathformer/perception/extrinsics.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "pathformer/perception/depth_frame.h"

namespace pathformer {
namespace {

constexpr char kRoot[] = "T_base_camera";

template <std::size_t N>
Status ReadVector(const YAML::Node& parent, const char* key, std::array<double, N>* out) {
  const YAML::Node node = parent[key];
  const std::string where = std::string(kRoot) + "." + key;
  if (!node.IsSequence() || node.size() != N) {
    return InvalidArgument(where + " must be a list of " + std::to_string(N) + " numbers");
  }
  for (std::size_t i = 0; i < N; ++i) {
    double v = 0.0;
    if (!node[i].IsScalar() || !YAML::convert<double>::decode(node[i], v)) {
      return InvalidArgument(where + "[" + std::to_string(i) + "] is not a number");
    }
    if (!std::isfinite(v)) {
      return InvalidArgument(where + "[" + std::to_string(i) + "] is not finite");
    }
    (*out)[i] = v;
  }
  return Status::Ok();
}

std::string Fmt(double v) {
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}

}  // namespace

Status ParseExtrinsicsYaml(const std::string& yaml_text, Eigen::Isometry3d* T_base_camera) {
  if (T_base_camera == nullptr) return InvalidArgument("ParseExtrinsicsYaml: null output");
  try {
    const YAML::Node doc = YAML::Load(yaml_text);
    if (!doc.IsMap() || !doc[kRoot]) return NotFound(std::string("missing key '") + kRoot + "'");
    const YAML::Node root = doc[kRoot];
    if (!root.IsMap()) return InvalidArgument(std::string(kRoot) + " must be a mapping");
    if (!root["translation_m"]) {
      return NotFound(std::string("missing key '") + kRoot + ".translation_m'");
    }
    std::array<double, 3> t{};
    if (Status s = ReadVector(root, "translation_m", &t); !s.ok()) return s;

    const bool has_q = static_cast<bool>(root["rotation_xyzw"]);
    const bool has_rpy = static_cast<bool>(root["rotation_rpy_rad"]);
    if (has_q == has_rpy) {
      return has_q ? InvalidArgument(std::string(kRoot) +
                                     ": give rotation_xyzw or rotation_rpy_rad, not both")
                   : NotFound(std::string("missing key '") + kRoot +
                              ".rotation_xyzw' (or rotation_rpy_rad)");
    }
    Eigen::Matrix3d R;
    if (has_q) {
      std::array<double, 4> q{};
      if (Status s = ReadVector(root, "rotation_xyzw", &q); !s.ok()) return s;
      const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);  // Eigen's constructor is (w, x, y, z)
      if (std::abs(quat.norm() - 1.0) > 1e-3) {
        return InvalidArgument(std::string(kRoot) + ".rotation_xyzw is not a unit quaternion (|q| = " +
                               Fmt(quat.norm()) + ")");
      }
      R = quat.normalized().toRotationMatrix();
    } else {
      std::array<double, 3> rpy{};
      if (Status s = ReadVector(root, "rotation_rpy_rad", &rpy); !s.ok()) return s;
      R = (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    *T_base_camera = T;
  } catch (const std::exception& e) {
    return InvalidArgument(std::string("extrinsics YAML: ") + e.what());
  }
  return Status::Ok();
}

Status LoadExtrinsics(const std::string& path, Eigen::Isometry3d* T_base_camera) {
  std::ifstream in(path);
  if (!in) return NotFound("cannot open extrinsics file '" + path + "'");
  std::stringstream buf;
  buf << in.rdbuf();
  Status s = ParseExtrinsicsYaml(buf.str(), T_base_camera);
  if (!s.ok()) return Status(s.code(), path + ": " + s.message());
  return s;
}

std::string ExtrinsicsToYaml(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  const Eigen::Vector3d t = T.translation();
  // RPY for the comment, same convention as the parser (R = Rz(yaw) Ry(pitch) Rx(roll)).
  const Eigen::Matrix3d R = T.linear();
  const double pitch = std::asin(std::max(-1.0, std::min(1.0, -R(2, 0))));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  std::ostringstream s;
  s << "# Camera optical frame (x right, y down, z forward) in the robot base frame.\n"
    << "# rpy_rad (for reading only): [" << Fmt(roll) << ", " << Fmt(pitch) << ", " << Fmt(yaw)
    << "]\n"
    << kRoot << ":\n"
    << "  translation_m: [" << Fmt(t.x()) << ", " << Fmt(t.y()) << ", " << Fmt(t.z()) << "]\n"
    << "  rotation_xyzw: [" << Fmt(q.x()) << ", " << Fmt(q.y()) << ", " << Fmt(q.z()) << ", "
    << Fmt(q.w()) << "]\n";
  return s.str();
}

Status SaveExtrinsics(const std::string& path, const Eigen::Isometry3d& T_base_camera) {
  if (Status s = ValidatePose(T_base_camera, "T_base_camera"); !s.ok()) return s;
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return NotFound("cannot write '" + tmp + "'");
    out << ExtrinsicsToYaml(T_base_camera);
    out.flush();
    if (!out) return Internal("write to '" + tmp + "' failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    std::remove(tmp.c_str());
    return Internal("cannot rename '" + tmp + "' to '" + path + "': " + err);
  }
  return Status::Ok();
}

}  // namespace pathformer
