#include "pathformer/perception/rendered_frames.h"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pathformer/planning/eval_corpus.h"

namespace pathformer {

RgbdView RenderedFrame::View(std::int64_t utime, bool with_color) const {
  RgbdView v;
  v.width = width;
  v.height = height;
  v.fx = fx;
  v.fy = fy;
  v.cx = cx;
  v.cy = cy;
  v.T_base_camera = T_base_camera;
  v.depth_m = depth_m.data();
  v.depth_size = depth_m.size();
  if (with_color) {
    v.rgb = rgb.data();
    v.rgb_size = rgb.size();
  }
  v.utime = utime;
  return v;
}

Status LoadRenderedFrames(const std::string& dir, std::vector<RenderedFrame>* out) {
  out->clear();
  std::ifstream in(dir + "/frames.json");
  if (!in) return NotFound("cannot read " + dir + "/frames.json");
  std::stringstream ss;
  ss << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ss.str());
  } catch (const std::exception& e) {
    return InvalidArgument(dir + "/frames.json: " + e.what());
  }
  try {
  for (const auto& f : j.at("frames")) {
    RenderedFrame fx;
    fx.level = f.at("level").get<std::string>();
    fx.seed = f.at("seed").get<int>();
    fx.width = f.at("width").get<int>();
    fx.height = f.at("height").get<int>();
    fx.fx = f.at("fx").get<double>();
    fx.fy = f.at("fy").get<double>();
    fx.cx = f.at("cx").get<double>();
    fx.cy = f.at("cy").get<double>();
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T(r, c) = f.at("T_base_camera").at(r).at(c).get<double>();
    fx.T_base_camera.matrix() = T;
    fx.file = f.at("file").get<std::string>();
    const std::string path = dir + "/" + fx.file;
    NpyBytes depth, rgb;
    Status s = ReadNpzMember(path, "depth_mm_le.npy", &depth);
    if (!s.ok()) return s;
    s = ReadNpzMember(path, "rgb.npy", &rgb);
    if (!s.ok()) return s;
    const size_t px = static_cast<size_t>(fx.width) * fx.height;
    if (depth.data.size() != 2 * px || rgb.data.size() != 3 * px) return InvalidArgument(path + ": arrays do not match the frame size");
    fx.depth_m.resize(px);
    for (size_t i = 0; i < px; ++i) {
      fx.depth_m[i] = 0.001f * static_cast<float>(depth.data[2 * i] | (depth.data[2 * i + 1] << 8));
    }
    fx.rgb = rgb.data;
    for (const auto& o : f.at("objects")) {
      TruthObject t;
      t.label = o.at("label").get<std::string>();
      t.shape = o.at("shape").get<std::string>();
      t.color = o.at("color").get<std::string>();
      for (int k = 0; k < 3; ++k) {
        t.centre_m[k] = o.at("centre_m").at(k).get<double>();
        t.size_m[k] = o.at("size_m").at(k).get<double>();
      }
      t.yaw_rad = o.at("yaw_rad").get<double>();
      t.visible_px = o.at("visible_px").get<int>();
      fx.objects.push_back(t);
    }
    fx.sequence = f.value("sequence", std::string());
    fx.target = f.value("target", -1);
    fx.destination = f.value("destination", -1);
    fx.instruction = f.value("instruction", std::string());
    if (f.contains("q")) fx.q = f.at("q").get<std::vector<double>>();
    if (!fx.q.empty() && fx.q.size() != 6) return InvalidArgument(path + ": q needs 6 joint positions");
    const int n_obj = static_cast<int>(fx.objects.size());
    if (fx.target < -1 || fx.target >= n_obj || fx.destination < -1 || fx.destination >= n_obj) {
      return InvalidArgument(path + ": target / destination index outside the frame's objects");
    }
    out->push_back(std::move(fx));
  }
  } catch (const std::exception& e) {
    return InvalidArgument(dir + "/frames.json: " + e.what());
  }
  return Status::Ok();
}

}  // namespace pathformer
