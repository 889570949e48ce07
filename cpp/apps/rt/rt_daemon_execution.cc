// Streaming and execution: a timed segment is streamed at the servo rate with the re-grounding
// checks (path blocked in a newer map, target moved), plus the gripper, settling and the straight
// final-approach move.
#include "rt_daemon.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Geometry>
#include <thread>

#include "log.h"
#include "pathformer/collision/collision_checker.h"
#include "pathformer/kinematics/ik_solver.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/perception/occupancy_map.h"
#include "pathformer/trajectory/arrival_check.h"
#include "pathformer/planning/motion_planner.h"
#include "pathformer/tasks/instruction.h"
#include "pathformer/trajectory/trajectory_timer.h"

namespace pathformer::rt {

Status Daemon::Settle(double max_s, bool final) {
  const ArrivalCheck& arrival = final ? *arrival_final_ : *arrival_;
  const double dt = 1.0 / cfg_.channels.servo_hz;
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t base_utime = std::max(NowUtime(), last_cmd_utime_ + static_cast<int64_t>(dt * 1e6));
  for (int i = 0;; ++i) {
    const Abort a = CurrentAbort();
    if (a != Abort::kNone) return FailedPrecondition(AbortReason(a));
    JointStateMsg js;
    const bool have = JointState(&js, nullptr);
    const ArrivalCheck::Report r = have ? arrival.Check(last_cmd_q_, js.q) : ArrivalCheck::Report();
    if (r.settled) return Status::Ok();
    const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (waited_s > max_s) {
      if (!have) return FailedPrecondition("settle: no joint state");
      LogLine(r.ok ? "info" : "error", r.ok ? "settle_within_bounds" : "not_arrived")
          .kv("tcp_error_mm", r.tcp_error_m * 1e3).kv("joint", r.joint + 1).kv("joint_error_rad", r.joint_error_rad)
          .kv("waited_s", waited_s);
      if (r.ok) return Status::Ok();  // held off by contact, or still creeping in: arrived
      return FailedPrecondition("settle: " + arrival.Describe(r, waited_s));
    }
    Status s = SendCommand(last_cmd_q_, Vec6::Zero(), 0, base_utime + static_cast<int64_t>(i * dt * 1e6));
    if (!s.ok() || !(s = CheckTracking()).ok()) return s;
    std::this_thread::sleep_until(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                           std::chrono::duration<double>((i + 1) * dt)));
  }
}

Status Daemon::MoveVertical(double dz_m, int64_t request_id) {
  if (std::abs(dz_m) < 1e-4) return Status::Ok();
  Eigen::Isometry3d T;
  Status s = model_->Forward(last_cmd_q_, &T);
  if (!s.ok()) return s;
  std::vector<Vector6d> q{last_cmd_q_};
  const int n = std::max(1, static_cast<int>(std::ceil(std::abs(dz_m) / 0.005)));
  for (int i = 1; i <= n; ++i) {
    Vector6d sol;
    IkSolver::Report rep;
    const Eigen::Vector3d p = T.translation() + Eigen::Vector3d(0, 0, dz_m * i / n);
    s = ik_->SolveToolDown(p, q.back(), &sol, &rep);
    if (!s.ok() || rep.pos_err_m > cfg_.daemon.tcp_tolerance_m) return NoSolution("no IK for the final approach");
    q.push_back(sol);
  }
  MotionSegment seg;
  if (!(s = timer_->Time(q, &seg.trajectory)).ok()) return s;
  bool interrupted = false;
  std::string why;
  TaskRequest none;
  return StreamSegment(seg, request_id, none, /*target_xy_m=*/nullptr, 0, &interrupted, &why);
}

Status Daemon::TiltTool(const std::array<double, 2>& tilt_rad, int64_t request_id) {
  if (tilt_rad[0] == 0.0 && tilt_rad[1] == 0.0) return Status::Ok();
  Eigen::Isometry3d T;
  Status s = model_->Forward(last_cmd_q_, &T);
  if (!s.ok()) return s;
  // Extrinsic rotations about base axes, applied at the TCP: it stays where the reach ended.
  Eigen::Isometry3d goal = T;
  goal.linear() = (Eigen::AngleAxisd(tilt_rad[1], Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(tilt_rad[0], Eigen::Vector3d::UnitX())).toRotationMatrix() * T.linear();
  Vector6d q_goal;
  IkSolver::Report rep;
  s = ik_->SolvePose(goal, last_cmd_q_, &q_goal, &rep);
  if (!s.ok() || rep.pos_err_m > cfg_.daemon.tcp_tolerance_m) return NoSolution("no IK for the tilted tool here");
  // A tilt of at most 45 deg is a wrist motion; a far IK branch (an elbow flip) is not a tilt.
  const double span = (q_goal - last_cmd_q_).cwiseAbs().maxCoeff();
  if (span > 1.6) return NoSolution("the tilted tool needs a " + std::to_string(span) + " rad joint motion here");
  const int n = std::max(1, static_cast<int>(std::ceil(span / 0.02)));
  std::vector<Vector6d> q;
  for (int i = 0; i <= n; ++i) q.push_back(last_cmd_q_ + (q_goal - last_cmd_q_) * (static_cast<double>(i) / n));
  const MapSnapshot snap = Snapshot();
  if (!(s = checker_->SetEnvironment(snap.tree, map_->T_base_map())).ok()) return s;
  PathReport path;
  s = checker_->CheckSampledPath(q, &path);
  if (s.code() == StatusCode::kCollision) return Status(s.code(), "the tilted tool would collide: " + s.message());
  if (!s.ok()) return s;
  MotionSegment seg;
  if (!(s = timer_->Time(q, &seg.trajectory)).ok()) return s;
  LogLine("info", "tilt").kv("request", request_id).kv("x_deg", tilt_rad[0] * 57.29577951308232)
      .kv("y_deg", tilt_rad[1] * 57.29577951308232).kv("joint_span_rad", span);
  bool interrupted = false;
  std::string why;
  TaskRequest none;
  return StreamSegment(seg, request_id, none, /*target_xy_m=*/nullptr, 0, &interrupted, &why);
}

Status Daemon::Gripper(int command, bool want_closed, int64_t request_id) {
  const double dt = 1.0 / cfg_.channels.servo_hz;
  const auto t0 = std::chrono::steady_clock::now();
  auto next = t0;
  bool seen = false;
  std::chrono::steady_clock::time_point seen_at;
  PublishStatus(request_id, Result::kPending, "", want_closed ? "gripper close" : "gripper open");
  const int64_t base_utime = std::max(NowUtime(), last_cmd_utime_ + static_cast<int64_t>(dt * 1e6));
  for (int i = 0;; ++i) {
    const Abort a = CurrentAbort();
    if (a != Abort::kNone) return FailedPrecondition(AbortReason(a));
    Status s = SendCommand(last_cmd_q_, Vec6::Zero(), command, base_utime + static_cast<int64_t>(i * dt * 1e6));
    if (!s.ok() || !(s = CheckTracking()).ok()) return s;
    JointStateMsg js;
    if (!seen && JointState(&js, nullptr) && js.gripper_closed == want_closed) {
      seen = true;
      seen_at = std::chrono::steady_clock::now();
    }
    const double since = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (seen && std::chrono::duration<double>(std::chrono::steady_clock::now() - seen_at).count() >= cfg_.daemon.gripper_settle_s) break;
    if (since > cfg_.daemon.gripper_wait_s + cfg_.daemon.gripper_settle_s) {
      if (!seen) LogLine("warn", "gripper_timeout").kv("want_closed", want_closed);
      break;
    }
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(dt));
    std::this_thread::sleep_until(next);
  }
  return Status::Ok();
}

Status Daemon::StreamSegment(const MotionSegment& seg, int64_t request_id, const TaskRequest& req,
                             const Eigen::Vector2d* target_xy_m, uint64_t map_version,
                             bool* interrupted, std::string* why) {
  *interrupted = false;
  const TimedTrajectory& tr = seg.trajectory;
  if (tr.size() == 0) return Status::Ok();
  const double dt = 1.0 / cfg_.channels.servo_hz;
  const int check_every = std::max(1, static_cast<int>(cfg_.channels.servo_hz / cfg_.daemon.reground_check_hz));
  const LatticeSpec& spec = policy_->info().lattice;
  // Re-grounding needs the segment's cells (a plain move such as the final approach has none).
  const bool has_cells = !seg.cells.empty() && seg.cells.size() == tr.waypoint_t_s.size();
  // The target is compared with where it was seen at grounding, not with the grasp cell: that
  // cell is the object's centre rounded to the 20 mm lattice (up to 14 mm off), which made a
  // 40 mm push in some directions look like 26 mm. A move of detection_move_cells lattice cells
  // changes the grasp cell, so the task is grounded again. Detection noise (sigma 3 mm per axis
  // in the twin) is far below one cell.
  const bool before_grasp = has_cells && seg.action == "grasp" && !req.target_label.empty() && target_xy_m != nullptr &&
                            target_xy_m->allFinite();
  const double moved_m = cfg_.daemon.detection_move_cells * spec.resolution_m;
  uint64_t arm_checked_version = map_version;  // the plan was checked against this map
  std::vector<Vec6> remaining_q;
  remaining_q.reserve(tr.size());
  auto t0 = std::chrono::steady_clock::now();
  const int64_t base_utime = std::max(NowUtime(), last_cmd_utime_ + static_cast<int64_t>(dt * 1e6));
  // The trajectory's clock tau advances by pace x dt per servo period (StreamPace: 1 unless the
  // arm falls behind its set-points); set-points between samples are interpolated. Command n goes
  // out at t0 + n dt with utime base + n dt; the last one is exactly the segment's end.
  const double t_end = tr.t_s.back();
  double tau = 0.0, pace = 1.0;
  size_t i = 0;  // the sample at or before tau
  for (int64_t n = 0;; ++n) {
    const Abort a = CurrentAbort();
    if (a != Abort::kNone) return FailedPrecondition(AbortReason(a));
    while (i + 1 < tr.size() && tr.t_s[i + 1] <= tau + 1e-9) ++i;
    const bool last = i + 1 >= tr.size() || tau >= t_end;
    Vec6 q = tr.q.back(), qd = tr.qd.back();
    if (!last) {
      const double w = std::clamp((tau - tr.t_s[i]) / (tr.t_s[i + 1] - tr.t_s[i]), 0.0, 1.0);
      q = (1.0 - w) * tr.q[i] + w * tr.q[i + 1];
      qd = ((1.0 - w) * tr.qd[i] + w * tr.qd[i + 1]) * pace;
    }
    Status s = SendCommand(q, qd, 0, base_utime + static_cast<int64_t>(std::llround(n * dt * 1e6)));
    if (!s.ok()) {
      LogLine("error", "command_refused").str("error", s.message());
      return Status(s.code(), "safety: " + s.message());
    }
    if (!(s = CheckTracking()).ok()) return s;
    // A held object the camera saw fall: the carry stops where it is (nothing is left to carry;
    // the arm does not sweep on with a dropped object's task).
    // A grasp the camera saw miss (the object still at its spot as the carry rises) or lose (the
    // object fell): a planned segment stops early and the caller grasps again; a plain move, which
    // has no re-plan, ends with the error.
    if (n % check_every == 0) {
      std::string evidence;
      if (GraspLost(&evidence)) {
        LogLine("warn", "grasp_lost").kv("request", request_id).str("why", evidence);
        if (!has_cells) return FailedPrecondition("grasp lost: " + evidence);
        *interrupted = true;
        *why = "grasp_lost";
        return Status::Ok();
      }
      if (has_cells && GraspMissed(&evidence)) {
        *interrupted = true;
        *why = "grasp_missed";
        return Status::Ok();
      }
    }
    // Checked from the segment's first sample on: a segment that starts after the map changed (an
    // obstacle that arrived while the gripper worked) must not run into it before the first check.
    if (has_cells && cfg_.daemon.reground && n % check_every == 0 && i + check_every < tr.size()) {
      const MapSnapshot snap = Snapshot();
      if (snap.version != map_version) {
        // Remaining waypoints of this segment ahead of the arm (not the column it is in: a held
        // object shows there).
        size_t k = 0;
        while (k + 1 < tr.waypoint_t_s.size() && tr.waypoint_t_s[k] <= tr.t_s[i]) ++k;
        const Cell here = seg.cells[k > 0 ? std::min(k - 1, seg.cells.size() - 1) : 0];
        for (size_t j = k; j < seg.cells.size(); ++j) {
          const Cell& c = seg.cells[j];
          if (std::abs(c[0] - here[0]) <= 2 && std::abs(c[1] - here[1]) <= 2) continue;
          bool action_column = false;  // the object's own surface is next to the grasp / place cells
          for (const Waypoint& w : req.waypoints) {
            if (!w.action.empty() && std::abs(c[0] - w.cell[0]) <= 1 && std::abs(c[1] - w.cell[1]) <= 1) action_column = true;
          }
          if (action_column) continue;
          if (spec.in_bounds(c) && (*snap.free)[spec.flat(c)] == 0) {
            *interrupted = true;
            *why = "path_blocked";
            LogLine("info", "path_blocked").kv("x", c[0]).kv("y", c[1]).kv("z", c[2])
                .kv("here_x", here[0]).kv("here_y", here[1]).kv("here_z", here[2]);
            return Status::Ok();
          }
        }
        // The TCP cells can stay free while an obstacle that moved in after the plan (one still
        // moving when the plan was made) touches a link or the gripper: the samples still to be
        // executed are checked against the newer map with the plan's own checker and padding,
        // except where the TCP is over the arm's own column (a held object shows there) or an
        // action column (the surfaces the task touches), as for the cells above. Each run of
        // consecutive kept samples is checked densely.
        if (snap.tree && snap.version != arm_checked_version) {
          arm_checked_version = snap.version;
          if (checker_->SetEnvironment(snap.tree, map_->T_base_map()).ok()) {
            auto excluded = [&](const Vec6& q) {
              Eigen::Isometry3d T;
              if (!model_->Forward(q, &T).ok()) return true;
              const long cx = std::lround(T.translation().x() / spec.resolution_m);
              const long cy = std::lround(T.translation().y() / spec.resolution_m);
              if (std::abs(cx - here[0]) <= 2 && std::abs(cy - here[1]) <= 2) return true;
              for (const Waypoint& w : req.waypoints) {
                if (!w.action.empty() && std::abs(cx - w.cell[0]) <= 1 && std::abs(cy - w.cell[1]) <= 1) return true;
              }
              return false;
            };
            PathReport rep;
            bool hit = false;
            remaining_q.clear();
            for (size_t j = i + 1; j <= tr.size() && !hit; ++j) {
              const bool keep = j < tr.size() && !excluded(tr.q[j]);
              if (keep) remaining_q.push_back(tr.q[j]);
              if ((!keep || j + 1 == tr.size()) && !remaining_q.empty()) {
                hit = checker_->CheckSampledPath(remaining_q, &rep).code() == StatusCode::kCollision;
                remaining_q.clear();
              }
            }
            if (hit) {
              *interrupted = true;
              *why = "path_blocked";
              LogLine("info", "path_blocked").str("by", "arm").str("link", rep.collision.link);
              return Status::Ok();
            }
          }
        }
      }
      if (before_grasp) {
        DetectionMsg now;
        const double best = NearestDetection(req.target_label, *target_xy_m, &now);
        if (std::isfinite(best) && best >= moved_m) {
          *interrupted = true;
          *why = "target_moved";
          LogLine("info", "target_moved").kv("moved_mm", best * 1e3)
              .kv("x_mm", now.position_m.x() * 1e3).kv("y_mm", now.position_m.y() * 1e3);
          return Status::Ok();
        }
      }
    }
    std::this_thread::sleep_until(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                           std::chrono::duration<double>((n + 1) * dt)));
    if (last) break;
    pace = StreamPace();
    tau = std::min(tau + pace * dt, t_end);
  }
  return Status::Ok();
}

double Daemon::NearestDetection(const std::string& label, const Eigen::Vector2d& xy_m, DetectionMsg* out) const {
  std::lock_guard<std::mutex> lock(m_);
  return NearestIn(dets_, label, xy_m, out);
}

double Daemon::NearestIn(const std::vector<DetectionMsg>& dets, const std::string& label, const Eigen::Vector2d& xy_m,
                         DetectionMsg* out) {
  double best = std::numeric_limits<double>::infinity();
  for (const DetectionMsg& d : dets) {
    if (d.label != label && CanonicalLabel(d.label) != label) continue;
    const double dist = (d.position_m.head<2>() - xy_m).norm();
    if (dist < best) {
      best = dist;
      if (out) *out = d;
    }
  }
  return best;
}

}  // namespace pathformer::rt
