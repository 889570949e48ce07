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

constexpr char kBaseCamera[] = "T_base_camera";
constexpr char kFlangeCamera[] = "T_flange_camera";

template <std::size_t N>
Status ReadVector(const YAML::Node& parent, const std::string& where, std::array<double, N>* out) {
  if (!parent.IsSequence() || parent.size() != N) {
    return InvalidArgument(where + " must be a list of " + std::to_string(N) + " numbers");
  }
  for (std::size_t i = 0; i < N; ++i) {
    double v = 0.0;
    if (!parent[i].IsScalar() || !YAML::convert<double>::decode(parent[i], v)) {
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

// The pose mapping under `key` (translation_m + one rotation key).
Status ParsePose(const YAML::Node& doc, const std::string& key, Eigen::Isometry3d* T_out) {
  const YAML::Node root = doc[key];
  if (!root.IsMap()) return InvalidArgument(key + " must be a mapping");
  if (!root["translation_m"]) return NotFound("missing key '" + key + ".translation_m'");
  std::array<double, 3> t{};
  if (Status s = ReadVector(root["translation_m"], key + ".translation_m", &t); !s.ok()) return s;
  const bool has_q = static_cast<bool>(root["rotation_xyzw"]);
  const bool has_rpy = static_cast<bool>(root["rotation_rpy_rad"]);
  if (has_q == has_rpy) {
    return has_q ? InvalidArgument(key + ": give rotation_xyzw or rotation_rpy_rad, not both")
                 : NotFound("missing key '" + key + ".rotation_xyzw' (or rotation_rpy_rad)");
  }
  Eigen::Matrix3d R;
  if (has_q) {
    std::array<double, 4> q{};
    if (Status s = ReadVector(root["rotation_xyzw"], key + ".rotation_xyzw", &q); !s.ok()) return s;
    const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);  // Eigen's constructor is (w, x, y, z)
    if (std::abs(quat.norm() - 1.0) > 1e-3) {
      return InvalidArgument(key + ".rotation_xyzw is not a unit quaternion (|q| = " + Fmt(quat.norm()) + ")");
    }
    R = quat.normalized().toRotationMatrix();
  } else {
    std::array<double, 3> rpy{};
    if (Status s = ReadVector(root["rotation_rpy_rad"], key + ".rotation_rpy_rad", &rpy); !s.ok()) return s;
    R = (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  *T_out = T;
  return Status::Ok();
}

Status ReadNumber(const YAML::Node& parent, const char* key, double* out) {
  const YAML::Node n = parent[key];
  if (!n) return Status::Ok();
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, *out) || !std::isfinite(*out) || *out < 0.0) {
    return InvalidArgument(std::string("calibration.") + key + " must be a finite number >= 0");
  }
  return Status::Ok();
}

Status ParseCalibration(const YAML::Node& c, ExtrinsicsRecord* r) {
  if (!c.IsMap()) return InvalidArgument("calibration must be a mapping");
  r->has_calibration = true;
  for (const auto& [key, dst] : {std::pair<const char*, std::string*>(std::make_pair("setup", &r->setup)),
                                 std::make_pair("method", &r->method), std::make_pair("date_utc", &r->date_utc)}) {
    if (c[key]) {
      if (!c[key].IsScalar()) return InvalidArgument(std::string("calibration.") + key + " must be a string");
      *dst = c[key].as<std::string>();
    }
  }
  if (!r->setup.empty() && r->setup != "eye_to_hand" && r->setup != "eye_in_hand") {
    return InvalidArgument("calibration.setup must be eye_to_hand or eye_in_hand, not '" + r->setup + "'");
  }
  if (c["views"] && (!c["views"].IsScalar() || !YAML::convert<int>::decode(c["views"], r->views) || r->views < 0)) {
    return InvalidArgument("calibration.views must be an integer >= 0");
  }
  if (Status s = ReadNumber(c, "reprojection_rms_px", &r->reprojection_rms_px); !s.ok()) return s;
  if (Status s = ReadNumber(c, "translation_rms_mm", &r->translation_rms_mm); !s.ok()) return s;
  if (Status s = ReadNumber(c, "rotation_rms_deg", &r->rotation_rms_deg); !s.ok()) return s;
  if (c["per_view"]) {
    if (!c["per_view"].IsSequence()) return InvalidArgument("calibration.per_view must be a list");
    for (std::size_t i = 0; i < c["per_view"].size(); ++i) {
      std::array<double, 3> v{};
      if (Status s = ReadVector(c["per_view"][i], "calibration.per_view[" + std::to_string(i) + "]", &v); !s.ok()) {
        return s;
      }
      r->per_view.push_back(v);
    }
  }
  return Status::Ok();
}

Status ReadFile(const std::string& path, std::string* text) {
  std::ifstream in(path);
  if (!in) return NotFound("cannot open extrinsics file '" + path + "'");
  std::stringstream buf;
  buf << in.rdbuf();
  *text = buf.str();
  return Status::Ok();
}

Status WriteAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return NotFound("cannot write '" + tmp + "'");
    out << text;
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

std::string PoseToYaml(const std::string& key, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  const Eigen::Vector3d t = T.translation();
  // RPY for the comment, same convention as the parser (R = Rz(yaw) Ry(pitch) Rx(roll)).
  const Eigen::Matrix3d R = T.linear();
  const double pitch = std::asin(std::max(-1.0, std::min(1.0, -R(2, 0))));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  std::ostringstream s;
  s << "# Camera optical frame (x right, y down, z forward) in the robot "
    << (key == kBaseCamera ? "base" : "flange (link6)") << " frame.\n"
    << "# rpy_rad (for reading only): [" << Fmt(roll) << ", " << Fmt(pitch) << ", " << Fmt(yaw) << "]\n"
    << key << ":\n"
    << "  translation_m: [" << Fmt(t.x()) << ", " << Fmt(t.y()) << ", " << Fmt(t.z()) << "]\n"
    << "  rotation_xyzw: [" << Fmt(q.x()) << ", " << Fmt(q.y()) << ", " << Fmt(q.z()) << ", " << Fmt(q.w())
    << "]\n";
  return s.str();
}

}  // namespace

Status ParseExtrinsicsRecord(const std::string& yaml_text, ExtrinsicsRecord* out) {
  if (out == nullptr) return InvalidArgument("ParseExtrinsicsRecord: null output");
  ExtrinsicsRecord r;
  try {
    const YAML::Node doc = YAML::Load(yaml_text);
    if (!doc.IsMap()) return InvalidArgument("the extrinsics file must be a YAML mapping");
    const bool base = static_cast<bool>(doc[kBaseCamera]), flange = static_cast<bool>(doc[kFlangeCamera]);
    if (base == flange) {
      return base ? InvalidArgument("give T_base_camera or T_flange_camera, not both")
                  : NotFound("missing key 'T_base_camera' (or T_flange_camera)");
    }
    r.pose_key = base ? kBaseCamera : kFlangeCamera;
    if (Status s = ParsePose(doc, r.pose_key, &r.pose); !s.ok()) return s;
    if (doc["camera_serial"]) {
      if (!doc["camera_serial"].IsScalar()) return InvalidArgument("camera_serial must be a string");
      r.camera_serial = doc["camera_serial"].as<std::string>();
    }
    if (doc["calibration"]) {
      if (Status s = ParseCalibration(doc["calibration"], &r); !s.ok()) return s;
    }
    if (!r.setup.empty() && (r.setup == "eye_to_hand") != base) {
      return InvalidArgument("calibration.setup " + r.setup + " does not match the pose key " + r.pose_key);
    }
  } catch (const std::exception& e) {
    return InvalidArgument(std::string("extrinsics YAML: ") + e.what());
  }
  *out = std::move(r);
  return Status::Ok();
}

std::string ExtrinsicsRecordToYaml(const ExtrinsicsRecord& r) {
  std::ostringstream s;
  s << "# Written by pathformer_calibrate; the daemon loads T_base_camera when camera_serial matches its own.\n";
  s << "camera_serial: \"" << r.camera_serial << "\"\n";
  if (r.has_calibration) {
    s << "calibration:\n"
      << "  setup: " << (r.setup.empty() ? "\"\"" : r.setup) << "\n"
      << "  method: \"" << r.method << "\"\n"
      << "  date_utc: \"" << r.date_utc << "\"\n"
      << "  views: " << r.views << "\n"
      << "  reprojection_rms_px: " << Fmt(r.reprojection_rms_px) << "\n"
      << "  translation_rms_mm: " << Fmt(r.translation_rms_mm) << "\n"
      << "  rotation_rms_deg: " << Fmt(r.rotation_rms_deg) << "\n"
      << "  per_view:  # [reprojection_px, translation_mm, rotation_deg]\n";
    for (const auto& v : r.per_view) {
      char line[128];
      std::snprintf(line, sizeof(line), "    - [%.4f, %.4f, %.5f]\n", v[0], v[1], v[2]);
      s << line;
    }
  }
  s << PoseToYaml(r.pose_key, r.pose);
  return s.str();
}

Status SaveExtrinsicsRecord(const std::string& path, const ExtrinsicsRecord& r) {
  if (r.pose_key != kBaseCamera && r.pose_key != kFlangeCamera) {
    return InvalidArgument("extrinsics record: pose_key must be T_base_camera or T_flange_camera");
  }
  if (Status s = ValidatePose(r.pose, r.pose_key.c_str()); !s.ok()) return s;
  return WriteAtomically(path, ExtrinsicsRecordToYaml(r));
}

Status LoadExtrinsicsForCamera(const std::string& path, const std::string& expected_serial,
                               Eigen::Isometry3d* T_base_camera, ExtrinsicsRecord* record) {
  if (T_base_camera == nullptr) return InvalidArgument("LoadExtrinsicsForCamera: null output");
  std::string text;
  if (Status s = ReadFile(path, &text); !s.ok()) return s;
  ExtrinsicsRecord r;
  if (Status s = ParseExtrinsicsRecord(text, &r); !s.ok()) return Status(s.code(), path + ": " + s.message());
  if (r.pose_key != kBaseCamera) {
    return FailedPrecondition(path + ": holds an eye-in-hand calibration (T_flange_camera); the daemon needs a "
                              "fixed camera's T_base_camera");
  }
  if (r.camera_serial.empty()) {
    return FailedPrecondition(path + ": has no camera_serial, so it cannot be checked against the camera "
                              "(write it with pathformer_calibrate, or add camera_serial: \"<serial>\")");
  }
  if (expected_serial.empty()) {
    return FailedPrecondition(path + ": is for camera '" + r.camera_serial +
                              "' but no camera_serial is configured (set camera_serial to the serial the camera "
                              "process runs with)");
  }
  if (r.camera_serial != expected_serial) {
    return FailedPrecondition(path + ": is for camera '" + r.camera_serial + "', not for the configured camera '" +
                              expected_serial + "' (calibrate this camera, or point extrinsics at its file)");
  }
  *T_base_camera = r.pose;
  if (record != nullptr) *record = std::move(r);
  return Status::Ok();
}

Status ParseExtrinsicsYaml(const std::string& yaml_text, Eigen::Isometry3d* T_base_camera) {
  if (T_base_camera == nullptr) return InvalidArgument("ParseExtrinsicsYaml: null output");
  try {
    const YAML::Node doc = YAML::Load(yaml_text);
    if (!doc.IsMap() || !doc[kBaseCamera]) return NotFound(std::string("missing key '") + kBaseCamera + "'");
    return ParsePose(doc, kBaseCamera, T_base_camera);
  } catch (const std::exception& e) {
    return InvalidArgument(std::string("extrinsics YAML: ") + e.what());
  }
}

Status LoadExtrinsics(const std::string& path, Eigen::Isometry3d* T_base_camera) {
  std::string text;
  if (Status s = ReadFile(path, &text); !s.ok()) return s;
  Status s = ParseExtrinsicsYaml(text, T_base_camera);
  if (!s.ok()) return Status(s.code(), path + ": " + s.message());
  return s;
}

std::string ExtrinsicsToYaml(const Eigen::Isometry3d& T) { return PoseToYaml(kBaseCamera, T); }

Status SaveExtrinsics(const std::string& path, const Eigen::Isometry3d& T_base_camera) {
  if (Status s = ValidatePose(T_base_camera, kBaseCamera); !s.ok()) return s;
  return WriteAtomically(path, ExtrinsicsToYaml(T_base_camera));
}

}  // namespace pathformer
