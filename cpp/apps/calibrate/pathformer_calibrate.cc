// pathformer_calibrate: hand-eye calibration of the cell's camera (docs/calibration.md).
//
//   pathformer_calibrate board --out board.png [--px-per-square N] [--margin-px N] [board options]
//   pathformer_calibrate solve --views views.yaml --out extrinsics.yaml [--urdf FILE] [--method M]
//                              [--no-refine] [--min-views N] [--skip-unusable] [--max-view-px P]
//                              [--max-rms-px P] [--max-view-mm MM] [--max-view-deg D]
//   pathformer_calibrate collect ...   (calibrate_collect.h: moves the arm through the daemon)
// board options: --squares-x N --squares-y N --square-m M --marker-m M --dictionary NAME
//
// solve prints one JSON line with the result and the residuals per view; it writes the extrinsics
// file only when every check passes. Exit status: 0 ok, 1 refused / failed (the reason is printed),
// 2 usage errors.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "calibrate_collect.h"
#include "pathformer/calibration/calibration_run.h"
#include "pathformer/calibration/charuco_board.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/perception/extrinsics.h"

namespace {

using namespace pathformer;

int Usage(const std::string& why) {
  std::fprintf(stderr,
               "pathformer_calibrate: %s\n"
               "usage: pathformer_calibrate board --out FILE.png [--px-per-square N] [--margin-px N] [board options]\n"
               "       pathformer_calibrate solve --views FILE --out FILE [--urdf FILE] [--method M] [--no-refine]\n"
               "                                  [--min-views N] [--skip-unusable] [--max-view-px P] [--max-rms-px P]\n"
               "                                  [--max-view-mm MM] [--max-view-deg D]\n"
               "       pathformer_calibrate collect --help\n"
               "board options: --squares-x N --squares-y N --square-m M --marker-m M --dictionary NAME\n",
               why.c_str());
  return 2;
}

bool ParseDouble(const std::string& s, double* out) {
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0';
}

bool ParseInt(const std::string& s, int* out) {
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  *out = static_cast<int>(v);
  return end != s.c_str() && *end == '\0';
}

int Board(const std::vector<std::string>& args) {
  BoardConfig bc;
  std::string out;
  int px = 200, margin = 100;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (i + 1 >= args.size()) return Usage(a + " needs a value");
    const std::string& v = args[++i];
    bool ok = true;
    if (a == "--out") out = v;
    else if (a == "--px-per-square") ok = ParseInt(v, &px);
    else if (a == "--margin-px") ok = ParseInt(v, &margin);
    else if (a == "--squares-x") ok = ParseInt(v, &bc.squares_x);
    else if (a == "--squares-y") ok = ParseInt(v, &bc.squares_y);
    else if (a == "--square-m") ok = ParseDouble(v, &bc.square_m);
    else if (a == "--marker-m") ok = ParseDouble(v, &bc.marker_m);
    else if (a == "--dictionary") bc.dictionary = v;
    else return Usage("board: unknown argument " + a);
    if (!ok) return Usage(a + ": '" + v + "' is not a number");
  }
  if (out.empty()) return Usage("board needs --out FILE.png");
  CharucoTarget target;
  Status s = CharucoTarget::Create(bc, &target);
  cv::Mat image;
  if (s.ok()) s = target.Draw(px, margin, &image);
  if (!s.ok()) {
    std::fprintf(stderr, "pathformer_calibrate: %s\n", s.ToString().c_str());
    return 1;
  }
  bool written = false;
  try {
    written = cv::imwrite(out, image);
  } catch (const cv::Exception& e) {
    std::fprintf(stderr, "pathformer_calibrate: %s\n", e.what());
  }
  if (!written) {
    std::fprintf(stderr, "pathformer_calibrate: cannot write '%s'\n", out.c_str());
    return 1;
  }
  std::printf("{\"board\": \"%s\", \"width_px\": %d, \"height_px\": %d, \"margin_px\": %d, \"px_per_square\": %d, "
              "\"squares_x\": %d, \"squares_y\": %d, \"square_m\": %.6f, \"marker_m\": %.6f, \"dictionary\": \"%s\"}\n",
              out.c_str(), image.cols, image.rows, margin, px, bc.squares_x, bc.squares_y, bc.square_m, bc.marker_m,
              bc.dictionary.c_str());
  return 0;
}

void PrintReport(const CalibrationReport& rep, const Status& s, const std::string& out_path) {
  const HandEyeResult& r = rep.result;
  const Eigen::Quaterniond q(r.X.linear());
  const Eigen::Vector3d t = r.X.translation();
  std::printf("{\"ok\": %s, \"setup\": \"%s\", \"method\": \"%s\", \"views_used\": %zu, \"views_skipped\": %zu, "
              "\"pose_key\": \"%s\", \"translation_m\": [%.6f, %.6f, %.6f], \"rotation_xyzw\": [%.8f, %.8f, %.8f, %.8f], "
              "\"rms_reprojection_px\": %.4f, \"rms_translation_mm\": %.4f, \"rms_rotation_deg\": %.5f, "
              "\"rotation_spread_deg\": [%.2f, %.2f], \"out\": \"%s\", \"per_view\": [",
              s.ok() ? "true" : "false", HandEyeSetupName(r.setup), r.method.c_str(), rep.used_views.size(),
              rep.skipped.size(), rep.record.pose_key.c_str(), t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w(),
              r.rms_reprojection_px, r.rms_translation_mm, r.rms_rotation_deg, r.rotation_spread_deg[0],
              r.rotation_spread_deg[1], s.ok() ? out_path.c_str() : "");
  for (std::size_t i = 0; i < r.per_view.size(); ++i) {
    const ViewResidual& v = r.per_view[i];
    std::printf("%s{\"view\": %d, \"px\": %.4f, \"mm\": %.4f, \"deg\": %.5f}", i ? ", " : "",
                i < rep.used_views.size() ? rep.used_views[i] : -1, v.reprojection_rms_px, v.translation_mm,
                v.rotation_deg);
  }
  std::printf("]}\n");
}

int Solve(const std::vector<std::string>& args) {
  std::string views_path, out_path, urdf = PATHFORMER_DEFAULT_URDF;
  CalibrationRunConfig cfg;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--no-refine") { cfg.hand_eye.refine = false; continue; }
    if (a == "--skip-unusable") { cfg.skip_unusable = true; continue; }
    if (i + 1 >= args.size()) return Usage(a + " needs a value");
    const std::string& v = args[++i];
    bool ok = true;
    if (a == "--views") views_path = v;
    else if (a == "--out") out_path = v;
    else if (a == "--urdf") urdf = v;
    else if (a == "--method") cfg.hand_eye.method = v;
    else if (a == "--min-views") ok = ParseInt(v, &cfg.hand_eye.min_views);
    else if (a == "--max-view-px") ok = ParseDouble(v, &cfg.hand_eye.max_view_reprojection_px);
    else if (a == "--max-rms-px") ok = ParseDouble(v, &cfg.hand_eye.max_rms_reprojection_px);
    else if (a == "--max-view-mm") ok = ParseDouble(v, &cfg.hand_eye.max_view_translation_mm);
    else if (a == "--max-view-deg") ok = ParseDouble(v, &cfg.hand_eye.max_view_rotation_deg);
    else return Usage("solve: unknown argument " + a);
    if (!ok) return Usage(a + ": '" + v + "' is not a number");
  }
  if (views_path.empty() || out_path.empty()) return Usage("solve needs --views FILE and --out FILE");
  ViewSet set;
  Status s = LoadViewSet(views_path, &set);
  RobotModel robot;
  bool need_robot = false;
  for (const CalibrationView& v : set.views) need_robot |= !v.has_pose;
  if (s.ok() && need_robot) s = RobotModel::Load(urdf, "link6", &robot);
  CalibrationReport rep;
  if (s.ok()) {
    s = RunCalibration(set, need_robot ? &robot : nullptr, cfg, &rep);
    if (!rep.result.per_view.empty() || s.ok()) PrintReport(rep, s, out_path);
  }
  if (s.ok()) s = SaveExtrinsicsRecord(out_path, rep.record);
  if (!s.ok()) {
    std::fprintf(stderr, "pathformer_calibrate: %s\n", s.ToString().c_str());
    return 1;
  }
  for (const std::string& k : rep.skipped) std::fprintf(stderr, "pathformer_calibrate: skipped %s\n", k.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return Usage("no mode (board, solve, collect)");
  const std::string mode = argv[1];
  std::vector<std::string> args(argv + 2, argv + argc);
  if (mode == "board") return Board(args);
  if (mode == "solve") return Solve(args);
  if (mode == "collect") return pathformer::calibrate::Collect(args);
  if (mode == "-h" || mode == "--help") return Usage("help"), 0;
  return Usage("unknown mode " + mode);
}
