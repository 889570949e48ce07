// The grasp's outcome: from the daemon's own perception (GraspMonitor on the tracker's objects and
// the TCP) by default, from the twin's holding_label only with oracle_detections. A real Lite 6
// gripper senses nothing, so on the real cell the camera is the only witness of a grasp.
#include <chrono>
#include <thread>

#include "log.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/perception/grasp_monitor.h"
#include "rt_daemon.h"

namespace pathformer::rt {

void Daemon::GraspClosed(int64_t request_id, const std::string& target_label) {
  if (!grasp_) return;
  Eigen::Isometry3d T;
  if (!model_->Forward(last_cmd_q_, &T).ok()) return;  // settled: the command is where the arm is
  std::lock_guard<std::mutex> lock(grasp_m_);
  const Status s = grasp_->Closed(sightings_utime_, T, sightings_);
  grasp_label_.clear();
  if (s.code() != StatusCode::kNotFound) {
    // The label the task grounded wins over a vote that has none yet ("" = unknown class).
    grasp_label_ = grasp_->object().label.empty() ? target_label : grasp_->object().label;
  }
  LogLine(s.ok() ? "info" : "warn", "grasp_closed").kv("request", request_id).str("object", grasp_label_)
      .kv("track", grasp_->object().track_id).str("status", s.ok() ? "ok" : s.message());
}

Status Daemon::JudgeGrasp(int64_t request_id, double wait_s, std::string* held_label, bool* missed, std::string* why) {
  if (!grasp_) {
    // The oracle: what the twin's physics says it holds.
    JointStateMsg now;
    JointState(&now, nullptr);
    *held_label = now.holding_label;
    *missed = held_label->empty();
    *why = *missed ? "the gripper holds nothing" : "the twin's holding_label: " + *held_label;
    return Status::Ok();
  }
  // Perception: the verdict so far; with wait_s, held still until the camera decides (the
  // monitor's own timeout, in frame time, gives kUnknown; the wall clock bound covers a camera
  // that stopped sending frames).
  const auto give_up = std::chrono::steady_clock::now() +
                       std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(wait_s));
  GraspVerdict v = GraspVerdict::kPending;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(grasp_m_);
      v = grasp_->verdict();
      *why = grasp_->why();
      *held_label = grasp_label_;
    }
    if (v != GraspVerdict::kPending || std::chrono::steady_clock::now() >= give_up) break;
    const Status s = Settle(0.25);  // hold the pose (a no-op once settled)
    if (!s.ok()) return s;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  *missed = v == GraspVerdict::kMissed;
  if (v == GraspVerdict::kLost) return FailedPrecondition("grasp lost: " + *held_label + " " + *why);
  if (wait_s > 0.0) {
    LogLine(*missed ? "warn" : "info", "grasp_check").kv("request", request_id).str("verdict", GraspVerdictName(v))
        .str("object", *held_label).str("why", *why);
    if (!*missed && v != GraspVerdict::kHeld) {
      // The rule when the camera cannot tell: no evidence of a miss (a miss leaves the object in
      // view at its spot), so the object counts as held.
      LogLine("warn", "grasp_unverified").kv("request", request_id).str("object", *held_label);
    }
  }
  if (*missed) held_label->clear();
  return Status::Ok();
}

bool Daemon::GraspMissed(std::string* why) const {
  if (!grasp_) return false;
  std::lock_guard<std::mutex> lock(grasp_m_);
  if (grasp_->verdict() != GraspVerdict::kMissed) return false;
  *why = grasp_->why();
  return true;
}

std::string Daemon::HeldLabel() const {
  if (!grasp_) {
    JointStateMsg js;
    return JointState(&js, nullptr) ? js.holding_label : std::string();
  }
  std::lock_guard<std::mutex> lock(grasp_m_);
  const GraspVerdict v = grasp_->verdict();
  return v == GraspVerdict::kPending || v == GraspVerdict::kHeld || v == GraspVerdict::kUnknown ? grasp_label_
                                                                                                 : std::string();
}

bool Daemon::GraspLost(std::string* why) const {
  if (!grasp_) return false;
  std::lock_guard<std::mutex> lock(grasp_m_);
  if (grasp_->verdict() != GraspVerdict::kLost) return false;
  *why = (grasp_label_.empty() ? std::string("the object") : grasp_label_) + " " + grasp_->why();
  return true;
}

void Daemon::GripperOpened() {
  if (!grasp_) return;
  std::lock_guard<std::mutex> lock(grasp_m_);
  grasp_->Opened();
  grasp_label_.clear();
}

}  // namespace pathformer::rt
