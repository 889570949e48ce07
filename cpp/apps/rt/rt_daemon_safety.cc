// Safety: the joint-state watchdog and heartbeat (safety thread), the abort conditions every
// streaming loop polls, and the last check of every joint command before it is published
// (limits, velocity, jumps; a refused command stops the task).
#include "rt_daemon.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include "log.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/trajectory/tracking_monitor.h"

namespace pathformer::rt {

void Daemon::SafetyLoop() {
  const double timeout_s = cfg_.channels.joint_state_timeout_ms * 1e-3;
  const double heartbeat_s = 1.0 / cfg_.channels.status_hz;
  auto next_beat = std::chrono::steady_clock::now();
  bool announced_wait = false;
  while (!shutdown_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const int64_t last = js_steady_atomic_us_.load();
    const double age = last == 0 ? 1e9 : (SteadyUs() - last) * 1e-6;
    if (!stale_ && age > timeout_s) {
      stale_ = true;
      counters_.stale_events++;
      {
        std::lock_guard<std::mutex> lock(m_);
        fresh_states_ = 0;
      }
      LogLine("warn", "stale_state").kv("age_ms", age * 1e3);
      PublishStatus(current_request_, current_request_ ? Result::kFailed : Result::kPending,
                    "no joint state for " + std::to_string(static_cast<int>(age * 1e3)) + " ms", "stopped_stale_state");
      cv_.notify_all();
    } else if (stale_ && age <= timeout_s) {
      bool resume = false;
      {
        std::lock_guard<std::mutex> lock(m_);
        resume = fresh_states_ >= cfg_.daemon.resume_after_states;
      }
      if (resume) {
        stale_ = false;
        LogLine("info", "ready").kv("joint_state_age_ms", age * 1e3);
        PublishStatus(last_request_, Result::kPending, "", "joint states resumed: ready");
        cv_.notify_all();
      }
    } else if (stale_ && last == 0 && !announced_wait) {
      announced_wait = true;
      LogLine("info", "waiting_for_joint_state");
    }
    const auto now = std::chrono::steady_clock::now();
    if (now >= next_beat) {
      next_beat = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(heartbeat_s));
      PublishStatus(last_request_, Result::kPending, "", "heartbeat auth " + gate_->AuthSummary());
    }
  }
}

Daemon::Abort Daemon::CurrentAbort() const {
  if (shutdown_) return Abort::kShutdown;
  if (estop_) return Abort::kEstop;
  const int64_t last = js_steady_atomic_us_.load();
  if (stale_ || last == 0 || (SteadyUs() - last) * 1e-3 > cfg_.channels.joint_state_timeout_ms) return Abort::kStale;
  if (preempt_) return Abort::kPreempt;
  return Abort::kNone;
}

std::string Daemon::AbortReason(Abort a) const {
  switch (a) {
    case Abort::kEstop: return "stopped: e-stop engaged";
    case Abort::kStale: return "stopped_stale_state: no joint state within " +
                               std::to_string(static_cast<int>(cfg_.channels.joint_state_timeout_ms)) + " ms";
    case Abort::kPreempt: return "preempted by a newer request";
    case Abort::kShutdown: return "daemon shutting down";
    case Abort::kSafety: return "safety limit";
    case Abort::kNone: break;
  }
  return "";
}

Status Daemon::SendCommand(const Vec6& q_in, const Vec6& qd_in, int gripper, int64_t utime_in) {
  if (cfg_.daemon.dry_run) return FailedPrecondition("dry run: joint commands are disabled");
  // Safety: clamp round-off, refuse anything else; a refused command stops the task.
  const double tol = cfg_.daemon.joint_limit_tolerance_rad;
  Vec6 q = q_in, qd = qd_in;
  const Vec6 vmax = model_->velocity_limit_rad_s() * cfg_.daemon.velocity_limit_scale;
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(q[i]) || !std::isfinite(qd[i])) return OutOfRange("non-finite joint command");
    if (q[i] < model_->lower_rad()[i] - tol || q[i] > model_->upper_rad()[i] + tol) {
      return OutOfRange("joint" + std::to_string(i + 1) + " command " + std::to_string(q[i]) + " rad outside its limits");
    }
    q[i] = std::clamp(q[i], model_->lower_rad()[i], model_->upper_rad()[i]);
    if (std::abs(qd[i]) > vmax[i] * 1.0001) {
      return OutOfRange("joint" + std::to_string(i + 1) + " velocity " + std::to_string(qd[i]) + " rad/s above its limit");
    }
    qd[i] = std::clamp(qd[i], -vmax[i], vmax[i]);
  }
  const int64_t now = std::max(utime_in, last_cmd_utime_ + 1);
  if (have_last_cmd_) {
    const double dt = std::max((now - last_cmd_utime_) * 1e-6, 1e-6);
    for (int i = 0; i < 6; ++i) {
      if (std::abs(q[i] - last_cmd_q_[i]) / dt > vmax[i] * 1.05 && std::abs(q[i] - last_cmd_q_[i]) > 1e-3) {
        return OutOfRange("joint" + std::to_string(i + 1) + " command jumps " +
                          std::to_string(q[i] - last_cmd_q_[i]) + " rad in " + std::to_string(dt * 1e3) + " ms");
      }
    }
  }
  CommandOut c;
  c.seq = ++seq_;
  c.utime = now;
  c.q = q;
  c.qd = qd;
  c.gripper = gripper;
  std::vector<uint8_t> bytes;
  Status s = EncodeCommand(c, gate_->servo_signer(), cfg_.channels.joint_command, &bytes);
  if (!s.ok()) return s;
  s = bus_.Publish(cfg_.channels.joint_command, bytes);
  if (!s.ok()) return s;
  counters_.commands++;
  tracker_->Command(SteadyUs() * 1e-6, q);
  last_cmd_q_ = q;
  last_cmd_utime_ = now;
  have_last_cmd_ = true;
  return Status::Ok();
}

Status Daemon::CheckTracking() {
  int64_t recv_us = 0;
  JointStateMsg js;
  {
    std::lock_guard<std::mutex> lock(m_);
    if (!have_js_ || js_steady_us_ == tracked_js_us_) return Status::Ok();  // nothing new to judge
    js = js_;
    recv_us = js_steady_us_;
  }
  tracked_js_us_ = recv_us;
  const TrackingMonitor::Report r = tracker_->Check(recv_us * 1e-6, js.q);
  if (r.ok) return Status::Ok();
  const auto& kc = tracker_->config();
  LogLine("error", "tracking_error").kv("joint", r.joint + 1).kv("error_rad", r.error_rad).kv("lead_rad", r.lead_rad)
      .kv("limit_rad", kc.max_error_rad).kv("grace_ms", kc.grace_s * 1e3);
  char b[240];
  std::snprintf(b, sizeof(b),
                "tracking: joint%d is %.3f rad off the set-points of the last %.0f ms (limit %.3f rad; "
                "%.3f rad behind the newest): streaming stopped, the arm holds its last set-point",
                r.joint + 1, r.error_rad, kc.grace_s * 1e3, kc.max_error_rad, r.lead_rad);
  return FailedPrecondition(b);
}

double Daemon::StreamPace() {
  JointStateMsg js;
  if (!JointState(&js, nullptr)) return 1.0;
  return tracker_->Pace(js.q, 1.0 / cfg_.channels.servo_hz);
}

}  // namespace pathformer::rt
