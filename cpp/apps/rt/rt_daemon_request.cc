// One request from start to end: wait for the first map, ground and plan, execute segment by
// segment, re-ground and re-plan when the path is blocked, the target moved, the grasp missed
// (grasp again) or the object slipped in the gripper, and report the result.
#include "rt_daemon.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <functional>
#include <limits>
#include <optional>
#include <thread>

#include "log.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/planning/motion_planner.h"
#include "pathformer/policy/onnx_policy.h"
#include "pathformer/tasks/instruction.h"
#include "pathformer/tasks/payload_clearance.h"
#include "pathformer/tasks/task_builder.h"
#include "pathformer/trajectory/tracking_monitor.h"

namespace pathformer::rt {
namespace {

std::string Mm(const Eigen::Vector3d& p) {
  char b[96];
  std::snprintf(b, sizeof(b), "%.0f %.0f %.0f", p.x(), p.y(), p.z());
  return b;
}

}  // namespace

void Daemon::HandleRequest(const TaskMsg& task) {
  const int64_t id = task.request_id;
  const auto t_start = std::chrono::steady_clock::now();
  auto fail = [&](const std::string& why) {
    counters_.done_failed++;
    LogLine("warn", "task_failed").kv("request", id).str("error", why);
    {
      std::lock_guard<std::mutex> lock(m_);
      worker_state_ = State::kIdle;
    }
    PublishStatus(id, Result::kFailed, why, "");
  };
  PublishStatus(id, Result::kPending, "", "planning");
  LogLine("info", "task").kv("request", id).kv("primitive", task.primitive).str("instruction", task.instruction)
      .str("target_mm", Mm(task.target_mm));
  // The first map, if the camera is there at all.
  const auto wait_until = t_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(cfg_.daemon.map_wait_s));
  while (Snapshot().version == 0 && std::chrono::steady_clock::now() < wait_until && CurrentAbort() == Abort::kNone) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (CurrentAbort() != Abort::kNone) return fail(AbortReason(CurrentAbort()));
  MapSnapshot map = Snapshot();
  if (map.version == 0) LogLine("warn", "no_map").kv("request", id);
  JointStateMsg js;
  if (!JointState(&js, nullptr)) return fail("no joint state");
  TaskRequest req;
  std::vector<DetectionMsg> dets;
  std::vector<uint8_t> carved;
  Status s = BuildTask(task, map, js, &req, &dets, &carved);
  if (!s.ok()) return fail("task: " + s.message());
  if (req.payload_supported)  // no spot lets the object reach the table / container floor
    LogLine("info", "place_on_support").kv("request", id).str("destination", req.destination);
  // While the gripper carries something, the plan keeps room for it below the TCP (the free mask
  // only keeps room for the tool): set at the grasp, or here for an object already held.
  std::optional<PayloadClearance> carrying;
  if (!HeldLabel().empty() && req.payload.present()) {
    carrying.emplace(policy_->info().lattice, PayloadClearanceConfig{});
    if (SetPayload(req, map, &*carrying).ok()) {
      carrying->Restrict(&carved);
    } else {
      carrying.reset();
    }
  }
  MotionPlan plan;
  s = PlanFrom(carved, map.tree, js.q, req, 0, task, &plan);
  if (!s.ok()) return fail("plan: " + s.message());
  PublishPlan(id, plan);
  if (cfg_.daemon.dry_run) {
    counters_.done_ok++;
    {
      std::lock_guard<std::mutex> lock(m_);
      worker_state_ = State::kIdle;
    }
    char log[160];
    std::snprintf(log, sizeof(log), "dry run: planned %zu segments%s, not executed", plan.segments.size(),
                  plan.used_fallback ? " (fallback)" : "");
    LogLine("info", "dry_run").kv("request", id).kv("segments", static_cast<int64_t>(plan.segments.size()));
    PublishStatus(id, Result::kOk, "", log);
    return;
  }
  have_last_cmd_ = false;  // the plan starts at the measured state
  tracker_->Reset();       // a new stream: set-points of an earlier request are not this one's
  {
    std::lock_guard<std::mutex> lock(m_);
    worker_state_ = State::kExecuting;
  }
  PublishStatus(id, Result::kPending, "", std::string("executing") + (plan.used_fallback ? " (fallback: A* or joint space)" : ""));
  std::deque<MotionSegment> segs(plan.segments.begin(), plan.segments.end());
  int replans = 0;
  bool fallback = plan.used_fallback;
  // Where the pick target was seen when the task was grounded (NaN: no pick, or not seen).
  auto target_ref = [&](const TaskRequest& r, const std::vector<DetectionMsg>& seen) -> Eigen::Vector2d {
    for (const Waypoint& w : r.waypoints) {
      if (w.action != "grasp" || r.target_label.empty()) continue;
      const LatticeSpec& spec = policy_->info().lattice;
      DetectionMsg d;
      const Eigen::Vector2d cell_xy = spec.resolution_m * Eigen::Vector2d(w.cell[0], w.cell[1]);
      if (std::isfinite(NearestIn(seen, r.target_label, cell_xy, &d))) return d.position_m.head<2>();
    }
    return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  };
  Eigen::Vector2d target_xy = target_ref(req, dets);
  // base_free / at: a freshly grounded task brings its own carved mask and the map it was
  // grounded on; otherwise the newest map is taken.
  auto replan = [&](const std::string& why, int first_waypoint, const TaskRequest& r,
                    const std::vector<uint8_t>* base_free = nullptr, const MapSnapshot* at = nullptr,
                    bool retry = false) -> Status {
    if (!retry) {
      if (++replans > cfg_.daemon.max_replans) return NoSolution("too many re-plans (" + why + ")");
      counters_.replans++;
    }
    map = at != nullptr ? *at : Snapshot();
    MotionPlan p;
    LogLine("info", "reground").kv("request", id).kv("reason", why).kv("from_waypoint", first_waypoint);
    PublishStatus(id, Result::kPending, "", "re-grounding: " + why);
    // The waypoints were grounded on the carved mask; the arm's own column may show a held object.
    std::vector<uint8_t> free = base_free != nullptr ? *base_free : *map.free;
    const LatticeSpec& spec = policy_->info().lattice;
    for (size_t k = std::max(first_waypoint, 0); k < r.waypoints.size(); ++k) {
      const Cell& c = r.waypoints[k].cell;
      if (spec.in_bounds(c) && omega_[spec.flat(c)]) free[spec.flat(c)] = 1;
    }
    Eigen::Isometry3d T;
    if (!HeldLabel().empty() && model_->Forward(last_cmd_q_, &T).ok()) {
      const Eigen::Vector3d c0 = T.translation() / spec.resolution_m;
      for (int dx = -2; dx <= 2; ++dx)
        for (int dy = -2; dy <= 2; ++dy)
          for (int dz = -4; dz <= 1; ++dz) {
            const Cell c{static_cast<int>(std::lround(c0.x())) + dx, static_cast<int>(std::lround(c0.y())) + dy,
                         static_cast<int>(std::lround(c0.z())) + dz};
            if (spec.in_bounds(c) && omega_[spec.flat(c)]) free[spec.flat(c)] = 1;
          }
    }
    if (carrying) {
      const int removed = carrying->Restrict(&free);
      LogLine("info", "payload_clearance").kv("request", id).kv("cells_removed", removed)
          .kv("payload_cells", carrying->payload().below_cells);
    }
    Status st = PlanFrom(free, map.tree, last_cmd_q_, r, first_waypoint, task, &p);
    if (!st.ok()) return st;
    PublishPlan(id, p);
    fallback = fallback || p.used_fallback;
    segs.assign(p.segments.begin(), p.segments.end());
    return Status::Ok();
  };
  int done_waypoint = -1;  // last task waypoint completed
  // The task grounded again from here (the target moved, or a grasp missed it): the fresh task
  // starts over from its first waypoint; done ones are not repeated for a pick (nothing is done
  // before the grasp: target_moved is only checked before it, and a missed grasp took nothing).
  auto reground_task = [&](const std::string& why) -> Status {
    JointStateMsg now;
    if (!JointState(&now, nullptr)) return FailedPrecondition("re-grounding: no joint state");
    now.q = last_cmd_q_;  // the plan continues from the last command
    std::vector<DetectionMsg> d2;
    TaskRequest fresh;
    std::vector<uint8_t> carved2;
    const MapSnapshot at = Snapshot();
    Status st = BuildTask(task, at, now, &fresh, &d2, &carved2);
    if (!st.ok()) return Status(st.code(), "re-grounding: " + st.message());
    st = replan(why, 0, fresh, &carved2, &at);
    if (!st.ok()) return Status(st.code(), "re-plan (" + why + "): " + st.message());
    req = fresh;
    target_xy = target_ref(req, d2);
    done_waypoint = -1;
    return Status::Ok();
  };
  // No way from here on this map: hold still and try again on newer maps for up to
  // blocked_wait_s (what blocks the arm may pass: a hand, an occluder and what the map fills in
  // below it); each try is the same re-plan, not another. attempt(s) makes one try into *s and
  // returns false to stop trying. Error: holding failed (an abort); the request must end.
  auto hold_and_retry = [&](Status* st, const std::function<bool(Status*)>& attempt) -> Status {
    const auto hold_until = std::chrono::steady_clock::now() +
                            std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double>(cfg_.daemon.blocked_wait_s));
    int tries = 0;
    while (!st->ok() && replans <= cfg_.daemon.max_replans && std::chrono::steady_clock::now() < hold_until) {
      const Status h = Settle(0.25);
      if (!h.ok()) return h;
      std::this_thread::sleep_for(std::chrono::milliseconds(150));  // a newer map
      ++tries;
      if (!attempt(st)) break;
    }
    if (tries > 0) LogLine("info", "blocked_wait").kv("request", id).kv("tries", tries).kv("ok", st->ok());
    return Status::Ok();
  };
  // A grasp that took nothing (the oracle's holding_label, or the camera's verdict at the close,
  // during the carry or before the release) or lost its object (seen fallen during the carry):
  // the gripper opens (a closed gripper could not take the next grasp) and the pick is grounded
  // again from here, where the object is now seen, max_regrasps times in all. Error: the request
  // fails with it ("grasp missed: ..." / "grasp lost: ...").
  int regrasps = 0;
  auto regrasp = [&](bool lost, const std::string& why) -> Status {
    const std::string what = lost ? "grasp lost" : "grasp missed";
    if (!lost) {
      LogLine("warn", "grasp_missed").kv("request", id).str("source", grasp_ ? "perception" : "oracle")
          .str("why", why).kv("regrasps", regrasps);
    }
    Status st = Gripper(1, false, id);
    if (!st.ok()) return st;
    GripperOpened();
    carrying.reset();
    if (regrasps >= cfg_.daemon.max_regrasps) return FailedPrecondition(what + ": " + why);
    ++regrasps;
    PublishStatus(id, Result::kPending, "", what + " (" + why + "): grasping again");
    return reground_task(lost ? "grasp_lost" : "grasp_missed");
  };
  while (!segs.empty()) {
    const MotionSegment seg = segs.front();
    bool interrupted = false;
    std::string why;
    s = StreamSegment(seg, id, req, &target_xy, map.version, &interrupted, &why);
    if (!s.ok()) return fail(s.message());
    if (interrupted) {
      if (why == "target_moved") {
        if (!(s = reground_task(why)).ok()) return fail(s.message());
        continue;
      }
      if (why == "grasp_missed" || why == "grasp_lost") {
        std::string evidence;
        if (why == "grasp_lost") GraspLost(&evidence);
        else GraspMissed(&evidence);
        if (!(s = regrasp(why == "grasp_lost", evidence)).ok()) return fail(s.message());
        continue;
      }
      s = replan(why, done_waypoint + 1, req);
      const Status held = hold_and_retry(&s, [&](Status* st) {
        *st = replan(why, done_waypoint + 1, req, nullptr, nullptr, /*retry=*/true);
        return true;
      });
      if (!held.ok()) return fail(held.message());
      if (!s.ok()) return fail("re-plan (" + why + "): " + s.message());
      continue;
    }
    segs.pop_front();
    done_waypoint = seg.task_waypoint;
    if (seg.action == "grasp") {
      // Final approach: the grasp cell is 10-30 mm above the object's top face (the lattice
      // rule); descend straight onto it (within grasp_clearance_m), close, and come back up so
      // that the next segment starts where it was planned.
      if (!(s = Settle(1.0)).ok()) return fail(s.message());
      double dz = 0.0;
      {
        Eigen::Isometry3d T;
        model_->Forward(last_cmd_q_, &T);
        DetectionMsg d;
        if (NearestDetection(req.target_label, T.translation().head<2>(), &d) < 0.05) {
          const double top = d.position_m.z() + d.size_m.z() / 2;
          dz = std::clamp(top + 0.006 - T.translation().z(), -0.025, 0.0);
        }
      }
      if (!(s = MoveVertical(dz, id)).ok()) return fail("final approach: " + s.message());
      if (!(s = Settle(0.5)).ok()) return fail(s.message());
      s = Gripper(2, true, id);
      if (!s.ok()) return fail(s.message());
      GraspClosed(id, req.target_label);
      if (!(s = MoveVertical(-dz, id)).ok()) return fail("final approach: " + s.message());
      // Did it hold? The oracle's holding_label says so now; the camera only once the carry
      // has lifted the object (or found nothing under the TCP at the close): its verdict stops
      // the carry (StreamSegment), and the release waits for it.
      std::string held_label, grasp_why;
      bool missed = false;
      if (!(s = JudgeGrasp(id, 0.0, &held_label, &missed, &grasp_why)).ok()) return fail(s.message());
      if (missed) {
        if (!(s = regrasp(false, grasp_why)).ok()) return fail(s.message());
        continue;
      }
      if (req.payload.present()) {
        carrying.emplace(policy_->info().lattice, PayloadClearanceConfig{});
        if (!SetPayload(req, Snapshot(), &*carrying).ok()) carrying.reset();
      }
      // Slip: the object sits off the TCP. Shift the remaining (place) waypoints so that the
      // object, not the TCP, ends where it was asked to go.
      std::this_thread::sleep_for(std::chrono::milliseconds(250));  // a fresh detection
      Eigen::Isometry3d T;
      model_->Forward(last_cmd_q_, &T);
      const LatticeSpec& spec = policy_->info().lattice;
      DetectionMsg held;
      const double best = NearestDetection(held_label, T.translation().head<2>(), &held);
      const Eigen::Vector2d offset = std::isfinite(best)
          ? Eigen::Vector2d(held.position_m.head<2>() - T.translation().head<2>()) : Eigen::Vector2d::Zero();
      const int dx = static_cast<int>(std::lround(offset.x() / spec.resolution_m));
      const int dy = static_cast<int>(std::lround(offset.y() / spec.resolution_m));
      if (best < 0.1 && (dx != 0 || dy != 0) && done_waypoint + 1 < static_cast<int>(req.waypoints.size())) {
        TaskRequest shifted = req;
        for (size_t k = done_waypoint + 1; k < shifted.waypoints.size(); ++k) {
          shifted.waypoints[k].cell[0] -= dx;
          shifted.waypoints[k].cell[1] -= dy;
        }
        LogLine("info", "slip").kv("request", id).kv("offset_mm_x", offset.x() * 1e3).kv("offset_mm_y", offset.y() * 1e3);
        if (replan("slip", done_waypoint + 1, shifted).ok()) {
          req = shifted;
        } else {
          LogLine("warn", "slip_not_compensated").kv("request", id);
        }
      }
      // The carry as planned (before the grasp, with the tool's room only) against the payload:
      // a transport cell whose payload box holds an obstacle is re-planned from here with those
      // cells taken out, before the arm moves.
      if (carrying) {
        const LatticeSpec& spec = policy_->info().lattice;
        std::vector<Cell> carry_cells;
        for (const MotionSegment& m : segs) {
          for (const Eigen::Vector3d& p : m.tcp_m)
            carry_cells.push_back({static_cast<int>(std::lround(p.x() / spec.resolution_m)),
                                   static_cast<int>(std::lround(p.y() / spec.resolution_m)),
                                   static_cast<int>(std::lround(p.z() / spec.resolution_m))});
          if (m.action == "release") break;
        }
        const int k = carrying->FirstBlocked(carry_cells);
        if (k >= 0) {
          LogLine("info", "payload_blocked").kv("request", id).kv("x", carry_cells[k][0]).kv("y", carry_cells[k][1])
              .kv("z", carry_cells[k][2]).kv("payload_cells", carrying->payload().below_cells);
          s = replan("payload_clearance", done_waypoint + 1, req);
          if (!s.ok()) {
            // No way with the margin around the footprint: the footprint itself is the floor.
            PayloadClearanceConfig tight;
            tight.margin_xy_cells = 0;
            carrying.emplace(policy_->info().lattice, tight);
            if (SetPayload(req, Snapshot(), &*carrying).ok()) {
              // The plan as it stands (a failed re-plan keeps it) may clear the footprint itself.
              s = carrying->FirstBlocked(carry_cells) < 0 ? Status::Ok()
                                                          : replan("payload_clearance", done_waypoint + 1, req);
            }
          }
          // Still no way: hold the object where it is and try on newer maps for a while, as for
          // a blocked path.
          const Status held = hold_and_retry(&s, [&](Status* st) {
            if (!SetPayload(req, Snapshot(), &*carrying).ok()) return false;
            *st = carrying->FirstBlocked(carry_cells) < 0
                      ? Status::Ok()
                      : replan("payload_clearance", done_waypoint + 1, req, nullptr, nullptr, /*retry=*/true);
            return true;
          });
          if (!held.ok()) return fail(held.message());
          if (!s.ok()) return fail("re-plan (payload_clearance): " + s.message());
        }
      }
    } else if (seg.action == "release") {
      if (!(s = Settle(1.0)).ok()) return fail(s.message());
      // Before letting go: the camera's verdict, if the carry did not bring one (held, or
      // unknown after its wait: the rule in grasp_monitor.h).
      std::string held_label, grasp_why;
      bool missed = false;
      const double wait_s = GraspMonitor::Config().decide_timeout_s + 1.0;
      if (!(s = JudgeGrasp(id, wait_s, &held_label, &missed, &grasp_why)).ok()) return fail(s.message());
      if (missed && grasp_) {
        if (!(s = regrasp(false, grasp_why)).ok()) return fail(s.message());
        continue;
      }
      s = Gripper(1, false, id);
      if (!s.ok()) return fail(s.message());
      GripperOpened();
      carrying.reset();
    }
  }
  if (!(s = TiltTool(req.tool_tilt_rad, id)).ok()) return fail("tilt: " + s.message());
  // Done only where the arm is: the end of the last segment (a reach's target) must be reached,
  // not only streamed (an adapter that dropped the stream without a word leaves the arm behind).
  if (!(s = Settle(1.0, /*final=*/true)).ok()) return fail(s.message());
  counters_.done_ok++;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  {
    std::lock_guard<std::mutex> lock(m_);
    worker_state_ = State::kIdle;
  }
  char log[200];
  std::snprintf(log, sizeof(log), "done in %.2f s, %d re-plans%s", secs, replans, fallback ? ", fallback (A* or joint space)" : "");
  LogLine("info", "task_done").kv("request", id).kv("s", secs).kv("replans", replans).kv("used_fallback", fallback);
  PublishStatus(id, Result::kOk, "", log);
}

}  // namespace pathformer::rt
