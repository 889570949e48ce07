#include "calibrate_collect.h"

#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <mutex>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "lcm_bus.h"
#include "pathformer/calibration/board_detector.h"
#include "pathformer/calibration/hand_eye.h"
#include "pathformer/calibration/view_set.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/security/key_file.h"
#include "pathformer/security/message_auth.h"
#include "rt_config.h"
#include "wire.h"

namespace pathformer::calibrate {
namespace {

using Clock = std::chrono::steady_clock;

int Usage(const std::string& why) {
  std::fprintf(stderr,
               "pathformer_calibrate collect: %s\n"
               "usage: pathformer_calibrate collect (--poses FILE | --manual N) --out DIR --capture-cmd CMD\n"
               "         --camera-serial S --width W --height H --fx F --fy F --cx C --cy C\n"
               "         [--setup eye_to_hand|eye_in_hand] [--channels FILE] [--lcm-url URL] [--settle-s S]\n"
               "         [--timeout-s S] [--retries N] [--urdf FILE] [--key-id ID (default cmd)] [--key-dir DIR]\n"
               "         [board options as for `board`]\n",
               why.c_str());
  return 2;
}

int Fail(const Status& s) {
  std::fprintf(stderr, "pathformer_calibrate collect: %s\n", s.message().c_str());
  return 1;
}

// The latest joint state and the status of our request, filled by the bus thread.
struct BusState {
  std::mutex m;
  std::condition_variable cv;
  bool have_state = false;
  rt::JointStateMsg state;
  int64_t state_recv_utime = 0;
  int64_t request_id = 0;
  rt::Result result = rt::Result::kPending;
  std::string error;
};

// Waits until the request is answered (OK / failed / rejected) or the deadline passes.
Status WaitForResult(BusState* b, int64_t request_id, double timeout_s) {
  std::unique_lock<std::mutex> lock(b->m);
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  while (!(b->request_id == request_id && b->result != rt::Result::kPending)) {
    if (b->cv.wait_until(lock, deadline) == std::cv_status::timeout) {
      return NoSolution("no answer from the daemon within " + std::to_string(timeout_s) + " s (is pathformer_rt running?)");
    }
  }
  if (b->result != rt::Result::kOk) return NoSolution("the daemon did not reach the pose: " + b->error);
  return Status::Ok();
}

// A joint state received after `after_utime` with every joint slower than still_rad_s.
Status WaitForStillState(BusState* b, int64_t after_utime, double timeout_s, rt::JointStateMsg* out) {
  constexpr double kStillRadS = 0.01;
  std::unique_lock<std::mutex> lock(b->m);
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  while (!(b->have_state && b->state_recv_utime > after_utime && b->state.qd.cwiseAbs().maxCoeff() < kStillRadS)) {
    if (b->cv.wait_until(lock, deadline) == std::cv_status::timeout) {
      return NoSolution(b->have_state ? "the arm did not come to rest (joint velocity above 0.01 rad/s)"
                                      : "no joint state on the bus (is the arm adapter or the twin running?)");
    }
  }
  *out = b->state;
  return Status::Ok();
}

bool ParseNumber(const std::string& s, double* out) {
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && std::isfinite(*out);
}

}  // namespace

Status CommandFrameSource::Capture(const std::string& path, cv::Mat* image) {
  std::remove(path.c_str());
  const std::string cmd = command_ + " '" + path + "'";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) return Internal("the capture command failed (exit status " + std::to_string(rc) + "): " + cmd);
  if (!std::ifstream(path).good()) return NotFound("the capture command wrote no image to '" + path + "'");
  try {
    *image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return InvalidArgument("cannot decode '" + path + "': " + e.what());
  }
  if (image->empty()) return InvalidArgument("'" + path + "' is not a readable image");
  return Status::Ok();
}

Status LoadReachTargets(const std::string& path, std::vector<std::array<double, 5>>* targets_mm) {
  targets_mm->clear();
  try {
    const YAML::Node doc = YAML::LoadFile(path);
    const YAML::Node t = doc["targets_mm"];
    if (!t.IsSequence() || t.size() == 0) return InvalidArgument(path + ": needs a non-empty list 'targets_mm'");
    for (std::size_t i = 0; i < t.size(); ++i) {
      std::array<double, 5> p{};
      if (!t[i].IsSequence() || (t[i].size() != 3 && t[i].size() != 5)) {
        return InvalidArgument(path + ": targets_mm[" + std::to_string(i) +
                               "] must be [x, y, z] (mm) or [x, y, z, tilt_x_deg, tilt_y_deg]");
      }
      for (std::size_t a = 0; a < t[i].size(); ++a) {
        if (!t[i][a].IsScalar() || !YAML::convert<double>::decode(t[i][a], p[a]) || !std::isfinite(p[a])) {
          return InvalidArgument(path + ": targets_mm[" + std::to_string(i) + "][" + std::to_string(a) +
                                 "] is not a finite number");
        }
      }
      if (std::fabs(p[3]) > 45.0 || std::fabs(p[4]) > 45.0) {
        return InvalidArgument(path + ": targets_mm[" + std::to_string(i) + "]: a tilt is at most 45 deg");
      }
      targets_mm->push_back(p);
    }
  } catch (const YAML::BadFile&) {
    return NotFound("cannot open poses file '" + path + "'");
  } catch (const std::exception& e) {
    return InvalidArgument(path + ": " + e.what());
  }
  return Status::Ok();
}

int Collect(const std::vector<std::string>& args) {
  std::string poses_path, out_dir, capture_cmd, url, urdf = PATHFORMER_DEFAULT_URDF;
  std::string key_id = "cmd", key_dir;  // the signing key of the reach requests
  std::string channels_path = rt::DefaultConfigPath("lcm_channels.yaml");
  if (const char* e = std::getenv("PATHFORMER_LCM_CONFIG")) channels_path = e;
  ViewSet set;
  double settle_s = 0.5, timeout_s = 60.0, manual = 0, w = 0, h = 0, retries_d = 1;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") return Usage("help"), 0;
    if (i + 1 >= args.size()) return Usage(a + " needs a value");
    const std::string& v = args[++i];
    bool ok = true;
    if (a == "--poses") poses_path = v;
    else if (a == "--manual") ok = ParseNumber(v, &manual) && manual >= 1;
    else if (a == "--out") out_dir = v;
    else if (a == "--capture-cmd") capture_cmd = v;
    else if (a == "--camera-serial") set.camera_serial = v;
    else if (a == "--setup") ok = ParseHandEyeSetup(v, &set.setup).ok();
    else if (a == "--channels") channels_path = v;
    else if (a == "--lcm-url") url = v;
    else if (a == "--key-id") key_id = v;
    else if (a == "--key-dir") key_dir = v;
    else if (a == "--urdf") urdf = v;
    else if (a == "--settle-s") ok = ParseNumber(v, &settle_s) && settle_s >= 0;
    else if (a == "--timeout-s") ok = ParseNumber(v, &timeout_s) && timeout_s > 0;
    else if (a == "--retries") ok = ParseNumber(v, &retries_d) && retries_d >= 0 && retries_d <= 10;
    else if (a == "--width") ok = ParseNumber(v, &w);
    else if (a == "--height") ok = ParseNumber(v, &h);
    else if (a == "--fx") ok = ParseNumber(v, &set.intrinsics.fx);
    else if (a == "--fy") ok = ParseNumber(v, &set.intrinsics.fy);
    else if (a == "--cx") ok = ParseNumber(v, &set.intrinsics.cx);
    else if (a == "--cy") ok = ParseNumber(v, &set.intrinsics.cy);
    else if (a == "--squares-x") { double d; ok = ParseNumber(v, &d); set.board.squares_x = static_cast<int>(d); }
    else if (a == "--squares-y") { double d; ok = ParseNumber(v, &d); set.board.squares_y = static_cast<int>(d); }
    else if (a == "--square-m") ok = ParseNumber(v, &set.board.square_m);
    else if (a == "--marker-m") ok = ParseNumber(v, &set.board.marker_m);
    else if (a == "--dictionary") set.board.dictionary = v;
    else return Usage("unknown argument " + a);
    if (!ok) return Usage(a + ": bad value '" + v + "'");
  }
  const int retries = static_cast<int>(retries_d);
  set.intrinsics.width = static_cast<int>(w);
  set.intrinsics.height = static_cast<int>(h);
  if ((poses_path.empty()) == (manual < 1)) return Usage("give --poses FILE or --manual N");
  if (out_dir.empty() || capture_cmd.empty() || set.camera_serial.empty()) {
    return Usage("--out, --capture-cmd and --camera-serial are required");
  }
  if (Status s = ValidateIntrinsics(set.intrinsics); !s.ok()) return Usage(s.message());
  CharucoTarget target;
  if (Status s = CharucoTarget::Create(set.board, &target); !s.ok()) return Usage(s.message());
  std::vector<std::array<double, 5>> targets;
  if (!poses_path.empty()) {
    if (Status s = LoadReachTargets(poses_path, &targets); !s.ok()) return Fail(s);
  } else {
    targets.resize(static_cast<std::size_t>(manual));
  }
  RobotModel robot;
  if (Status s = RobotModel::Load(urdf, "link6", &robot); !s.ok()) return Fail(s);
  if (std::system(("mkdir -p '" + out_dir + "'").c_str()) != 0) return Fail(NotFound("cannot create " + out_dir));
  rt::ChannelsConfig ch;
  if (Status s = rt::LoadChannelsConfig(channels_path, &ch); !s.ok()) return Fail(s);
  if (!url.empty()) ch.lcm_url = url;
  // Reach requests move the arm: they are signed like pathformer_cmd's (docs/security.md).
  AuthKey key;
  if (Status s = LoadKeyFile(KeyPath(KeyDir(key_dir.empty() ? ch.key_dir : key_dir), key_id), &key); !s.ok()) {
    return Fail(s);
  }
  AuthSigner signer(key);

  rt::LcmBus bus;
  if (Status s = bus.Open(ch.lcm_url); !s.ok()) return Fail(s);
  BusState b;
  bus.Subscribe(ch.joint_state, 4, [&](const uint8_t* d, size_t n, int64_t recv) {
    rt::JointStateMsg js;
    if (!rt::DecodeJointState(d, n, &js).ok()) return;  // counted by nobody: collect only needs valid states
    std::lock_guard<std::mutex> lock(b.m);
    b.state = js;
    b.have_state = true;
    b.state_recv_utime = recv;
    b.cv.notify_all();
  });
  bus.Subscribe(ch.status, 64, [&](const uint8_t* d, size_t n, int64_t) {
    rt::StatusOut st;
    if (!rt::DecodeStatus(d, n, &st).ok()) return;
    std::lock_guard<std::mutex> lock(b.m);
    // The first final answer for the request counts: the daemon's heartbeats repeat the last
    // request id with RESULT_PENDING after it finished, and must not undo the answer.
    if (st.request_id != b.request_id || st.result == rt::Result::kPending || b.result != rt::Result::kPending) return;
    b.result = st.result;
    b.error = st.error_message;
    b.cv.notify_all();
  });
  bus.Start();

  CommandFrameSource source(capture_cmd);
  int64_t next_id = (rt::NowUtime() & ((int64_t(1) << 40) - 1)) * 16 + 1;
  std::vector<std::string> skipped;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const std::string tag = "pose " + std::to_string(i);
    if (!poses_path.empty()) {
      Status s;
      // A reach the daemon failed (e.g. stopped on a late joint state) is sent again, `retries` times.
      for (int attempt = 0; attempt <= retries; ++attempt) {
        rt::TaskMsg task;
        task.request_id = next_id++;
        task.primitive = rt::kPrimReach;
        task.target_mm = Eigen::Vector3d(targets[i][0], targets[i][1], targets[i][2]);
        if (targets[i][3] != 0.0 || targets[i][4] != 0.0) {  // a tilted reach: the daemon's text form
          char text[160];
          std::snprintf(text, sizeof(text), "reach %.3f %.3f %.3f tilt %.3f %.3f", targets[i][0], targets[i][1],
                        targets[i][2], targets[i][3], targets[i][4]);
          task.primitive = rt::kPrimParse;
          task.instruction = text;
        }
        std::vector<uint8_t> bytes;
        {
          std::lock_guard<std::mutex> lock(b.m);
          b.request_id = task.request_id;
          b.result = rt::Result::kPending;
        }
        s = rt::EncodeTask(task, &signer, ch.task_request, &bytes);
        if (s.ok()) s = bus.Publish(ch.task_request, bytes);
        if (s.ok()) s = WaitForResult(&b, task.request_id, timeout_s);
        if (s.ok() || s.message().find("no answer") != std::string::npos) break;
        std::fprintf(stderr, "%s: %s%s\n", tag.c_str(), s.message().c_str(), attempt < retries ? " (sent again)" : "");
      }
      if (!s.ok()) {
        if (s.message().find("no answer") != std::string::npos) {
          bus.Stop();
          (void)SaveViewSet(out_dir + "/views.yaml", set);  // what was captured, for inspection
          return Fail(Status(s.code(), tag + ": " + s.message()));
        }
        skipped.push_back(tag + ": " + s.message());
        continue;
      }
    } else {
      std::fprintf(stderr, "move the arm to view %zu of %zu, hold it still, press Enter\n", i + 1, targets.size());
      std::string line;
      if (!std::getline(std::cin, line)) break;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(settle_s));
    rt::JointStateMsg js;
    if (Status s = WaitForStillState(&b, rt::NowUtime(), std::max(2.0, settle_s * 4), &js); !s.ok()) {
      skipped.push_back(tag + ": " + s.message());
      std::fprintf(stderr, "%s: skipped: %s\n", tag.c_str(), s.message().c_str());
      continue;
    }
    char name[32];
    std::snprintf(name, sizeof(name), "view_%03zu.png", set.views.size());
    const std::string path = out_dir + "/" + name;
    cv::Mat image;
    BoardObservation obs;
    Status s = source.Capture(path, &image);
    if (s.ok()) s = DetectBoard(image, target, set.intrinsics, DetectorConfig(), &obs);
    if (!s.ok()) {
      skipped.push_back(tag + ": " + s.message());
      std::fprintf(stderr, "%s: skipped: %s\n", tag.c_str(), s.message().c_str());
      std::remove(path.c_str());
      if (s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kInternal) {
        bus.Stop();
        return Fail(Status(s.code(), tag + ": " + s.message()));  // a source that cannot work: stop
      }
      continue;
    }
    CalibrationView v;
    v.image = name;
    v.has_joints = true;
    for (int j = 0; j < 6; ++j) v.joints_rad[j] = js.q(j);
    v.utime = js.utime;
    set.views.push_back(v);
    std::fprintf(stderr, "%s: captured %s (%zu corners, %.2f px)\n", tag.c_str(), name, obs.corner_ids.size(),
                 obs.reprojection_rms_px);
  }
  bus.Stop();

  std::vector<Eigen::Isometry3d> flange;
  for (const CalibrationView& v : set.views) {
    RobotModel::JointVector q;
    for (int j = 0; j < 6; ++j) q(j) = v.joints_rad[j];
    Eigen::Isometry3d T;
    if (robot.Forward(q, &T).ok()) flange.push_back(T);
  }
  double spread[2] = {0, 0};
  RotationSpreadDeg(flange, &spread[0], &spread[1]);
  const std::string views_path = out_dir + "/views.yaml";
  if (Status s = SaveViewSet(views_path, set); !s.ok()) return Fail(s);
  for (const std::string& k : skipped) std::fprintf(stderr, "skipped %s\n", k.c_str());
  std::printf("{\"views\": %zu, \"skipped\": %zu, \"rotation_spread_deg\": [%.2f, %.2f], \"out\": \"%s\"}\n",
              set.views.size(), skipped.size(), spread[0], spread[1], views_path.c_str());
  const HandEyeConfig limits;
  if (static_cast<int>(set.views.size()) < limits.min_views || spread[0] < limits.min_rotation_spread_deg ||
      spread[1] < limits.min_second_axis_spread_deg) {
    std::fprintf(stderr,
                 "pathformer_calibrate collect: warning: %zu views spreading %.1f / %.1f deg: solve will refuse "
                 "this set (need %d views and %.0f / %.0f deg; tool-down reach poses turn about one axis only, "
                 "add tilted poses [x, y, z, tilt_x_deg, tilt_y_deg] or views with --manual)\n",
                 set.views.size(), spread[0], spread[1], limits.min_views, limits.min_rotation_spread_deg,
                 limits.min_second_axis_spread_deg);
    return 1;
  }
  return 0;
}

}  // namespace pathformer::calibrate
