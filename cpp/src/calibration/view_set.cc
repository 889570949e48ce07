#include "pathformer/calibration/view_set.h"

#include <cmath>
#include <exception>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace pathformer {
namespace {

std::string Fmt(double v) {
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}

Status ReadNumber(const YAML::Node& parent, const char* key, const std::string& where, bool required,
                  double* out) {
  const YAML::Node n = parent[key];
  if (!n) return required ? NotFound("missing key '" + where + "." + key + "'") : Status::Ok();
  double v = 0.0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v)) {
    return InvalidArgument(where + "." + key + " is not a number");
  }
  if (!std::isfinite(v)) return InvalidArgument(where + "." + key + " is not finite");
  *out = v;
  return Status::Ok();
}

Status ReadInt(const YAML::Node& parent, const char* key, const std::string& where, bool required, int* out) {
  const YAML::Node n = parent[key];
  if (!n) return required ? NotFound("missing key '" + where + "." + key + "'") : Status::Ok();
  int v = 0;
  if (!n.IsScalar() || !YAML::convert<int>::decode(n, v)) {
    return InvalidArgument(where + "." + key + " is not an integer");
  }
  *out = v;
  return Status::Ok();
}

template <std::size_t N>
Status ReadList(const YAML::Node& parent, const char* key, const std::string& where, std::array<double, N>* out) {
  const YAML::Node n = parent[key];
  const std::string name = where + "." + key;
  if (!n.IsSequence() || n.size() != N) {
    return InvalidArgument(name + " must be a list of " + std::to_string(N) + " numbers");
  }
  for (std::size_t i = 0; i < N; ++i) {
    double v = 0.0;
    if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], v)) {
      return InvalidArgument(name + "[" + std::to_string(i) + "] is not a number");
    }
    if (!std::isfinite(v)) return InvalidArgument(name + "[" + std::to_string(i) + "] is not finite");
    (*out)[i] = v;
  }
  return Status::Ok();
}

Status ReadPose(const YAML::Node& n, const std::string& where, Eigen::Isometry3d* T) {
  if (!n.IsMap()) return InvalidArgument(where + " must be a mapping {translation_m, rotation_xyzw}");
  std::array<double, 3> t{};
  std::array<double, 4> q{};
  if (Status s = ReadList(n, "translation_m", where, &t); !s.ok()) return s;
  if (Status s = ReadList(n, "rotation_xyzw", where, &q); !s.ok()) return s;
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (std::abs(quat.norm() - 1.0) > 1e-3) return InvalidArgument(where + ".rotation_xyzw is not a unit quaternion");
  *T = Eigen::Isometry3d::Identity();
  T->linear() = quat.normalized().toRotationMatrix();
  T->translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  return Status::Ok();
}

std::string JoinPath(const std::string& dir, const std::string& file) {
  if (dir.empty() || (!file.empty() && file[0] == '/')) return file;
  return dir.back() == '/' ? dir + file : dir + "/" + file;
}

Status ParseRoot(const YAML::Node& doc, const std::string& base_dir, ViewSet* set) {
  if (!doc.IsMap()) return InvalidArgument("the views file must be a YAML mapping");
  if (!doc["setup"] || !doc["setup"].IsScalar()) return NotFound("missing key 'setup' (eye_to_hand | eye_in_hand)");
  if (Status s = ParseHandEyeSetup(doc["setup"].as<std::string>(), &set->setup); !s.ok()) return s;
  if (!doc["camera_serial"] || !doc["camera_serial"].IsScalar() || doc["camera_serial"].as<std::string>().empty()) {
    return NotFound("missing key 'camera_serial' (the serial of the camera the images come from)");
  }
  set->camera_serial = doc["camera_serial"].as<std::string>();

  const YAML::Node k = doc["intrinsics"];
  if (!k.IsMap()) return NotFound("missing mapping 'intrinsics'");
  PinholeCamera& in = set->intrinsics;
  if (Status s = ReadNumber(k, "fx", "intrinsics", true, &in.fx); !s.ok()) return s;
  if (Status s = ReadNumber(k, "fy", "intrinsics", true, &in.fy); !s.ok()) return s;
  if (Status s = ReadNumber(k, "cx", "intrinsics", true, &in.cx); !s.ok()) return s;
  if (Status s = ReadNumber(k, "cy", "intrinsics", true, &in.cy); !s.ok()) return s;
  if (Status s = ReadInt(k, "width", "intrinsics", true, &in.width); !s.ok()) return s;
  if (Status s = ReadInt(k, "height", "intrinsics", true, &in.height); !s.ok()) return s;
  if (k["distortion"]) {
    if (Status s = ReadList(k, "distortion", "intrinsics", &in.distortion); !s.ok()) return s;
  }
  if (Status s = ValidateIntrinsics(in); !s.ok()) return s;

  const YAML::Node b = doc["board"];
  if (!b.IsMap()) return NotFound("missing mapping 'board'");
  BoardConfig& bc = set->board;
  if (Status s = ReadInt(b, "squares_x", "board", true, &bc.squares_x); !s.ok()) return s;
  if (Status s = ReadInt(b, "squares_y", "board", true, &bc.squares_y); !s.ok()) return s;
  if (Status s = ReadNumber(b, "square_m", "board", true, &bc.square_m); !s.ok()) return s;
  if (Status s = ReadNumber(b, "marker_m", "board", true, &bc.marker_m); !s.ok()) return s;
  if (!b["dictionary"] || !b["dictionary"].IsScalar()) return NotFound("missing key 'board.dictionary'");
  bc.dictionary = b["dictionary"].as<std::string>();

  const YAML::Node views = doc["views"];
  if (!views.IsSequence()) return NotFound("missing list 'views'");
  for (std::size_t i = 0; i < views.size(); ++i) {
    const YAML::Node v = views[i];
    const std::string where = "views[" + std::to_string(i) + "]";
    if (!v.IsMap()) return InvalidArgument(where + " must be a mapping");
    CalibrationView cv;
    if (!v["image"] || !v["image"].IsScalar() || v["image"].as<std::string>().empty()) {
      return NotFound("missing key '" + where + ".image'");
    }
    cv.image = v["image"].as<std::string>();
    cv.image_path = JoinPath(base_dir, cv.image);
    if (v["joints_rad"]) {
      if (Status s = ReadList(v, "joints_rad", where, &cv.joints_rad); !s.ok()) return s;
      cv.has_joints = true;
    }
    if (v["T_base_flange"]) {
      if (Status s = ReadPose(v["T_base_flange"], where + ".T_base_flange", &cv.T_base_flange); !s.ok()) return s;
      cv.has_pose = true;
    }
    if (!cv.has_joints && !cv.has_pose) return NotFound(where + " needs joints_rad or T_base_flange");
    if (v["utime"]) {
      long long u = 0;
      if (!v["utime"].IsScalar() || !YAML::convert<long long>::decode(v["utime"], u)) {
        return InvalidArgument(where + ".utime is not an integer");
      }
      cv.utime = u;
    }
    set->views.push_back(std::move(cv));
  }
  return Status::Ok();
}

}  // namespace

Status ParseViewSet(const std::string& yaml_text, const std::string& base_dir, ViewSet* out) {
  if (out == nullptr) return InvalidArgument("ParseViewSet: null output");
  ViewSet set;
  try {
    if (Status s = ParseRoot(YAML::Load(yaml_text), base_dir, &set); !s.ok()) return s;
  } catch (const std::exception& e) {
    return InvalidArgument(std::string("views YAML: ") + e.what());
  }
  *out = std::move(set);
  return Status::Ok();
}

Status LoadViewSet(const std::string& path, ViewSet* out) {
  std::ifstream in(path);
  if (!in) return NotFound("cannot open views file '" + path + "'");
  std::stringstream buf;
  buf << in.rdbuf();
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash);
  Status s = ParseViewSet(buf.str(), dir, out);
  if (!s.ok()) return Status(s.code(), path + ": " + s.message());
  return s;
}

std::string ViewSetToYaml(const ViewSet& set) {
  std::ostringstream s;
  const PinholeCamera& k = set.intrinsics;
  const BoardConfig& b = set.board;
  s << "setup: " << HandEyeSetupName(set.setup) << "\n"
    << "camera_serial: \"" << set.camera_serial << "\"\n"
    << "intrinsics: {width: " << k.width << ", height: " << k.height << ", fx: " << Fmt(k.fx)
    << ", fy: " << Fmt(k.fy) << ", cx: " << Fmt(k.cx) << ", cy: " << Fmt(k.cy) << ", distortion: ["
    << Fmt(k.distortion[0]) << ", " << Fmt(k.distortion[1]) << ", " << Fmt(k.distortion[2]) << ", "
    << Fmt(k.distortion[3]) << ", " << Fmt(k.distortion[4]) << "]}\n"
    << "board: {squares_x: " << b.squares_x << ", squares_y: " << b.squares_y << ", square_m: " << Fmt(b.square_m)
    << ", marker_m: " << Fmt(b.marker_m) << ", dictionary: " << b.dictionary << "}\n"
    << "views:\n";
  for (const CalibrationView& v : set.views) {
    s << "  - image: \"" << v.image << "\"\n";
    if (v.has_joints) {
      s << "    joints_rad: [";
      for (int j = 0; j < 6; ++j) s << (j ? ", " : "") << Fmt(v.joints_rad[j]);
      s << "]\n";
    }
    if (v.has_pose) {
      const Eigen::Quaterniond q(v.T_base_flange.linear());
      const Eigen::Vector3d t = v.T_base_flange.translation();
      s << "    T_base_flange: {translation_m: [" << Fmt(t.x()) << ", " << Fmt(t.y()) << ", " << Fmt(t.z())
        << "], rotation_xyzw: [" << Fmt(q.x()) << ", " << Fmt(q.y()) << ", " << Fmt(q.z()) << ", " << Fmt(q.w())
        << "]}\n";
    }
    s << "    utime: " << v.utime << "\n";
  }
  return s.str();
}

Status SaveViewSet(const std::string& path, const ViewSet& set) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) return NotFound("cannot write views file '" + path + "'");
  out << ViewSetToYaml(set);
  out.flush();
  if (!out) return Internal("write to '" + path + "' failed");
  return Status::Ok();
}

}  // namespace pathformer
