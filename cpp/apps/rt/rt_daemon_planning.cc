// The planning worker: takes requests off the queue one at a time, grounds a task on the
// current map and detections (TaskBuilder), plans it (MotionPlanner with its fallbacks,
// geofenced to Omega) and publishes the plan.
#include "rt_daemon.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>

#include "log.h"
#include "pathformer/collision/collision_checker.h"
#include "pathformer/collision/link_kinematics.h"
#include "pathformer/kinematics/ik_solver.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/perception/occupancy_map.h"
#include "pathformer/planning/motion_planner.h"
#include "pathformer/planning/planner.h"
#include "pathformer/policy/onnx_policy.h"
#include "pathformer/tasks/instruction.h"
#include "pathformer/tasks/payload_clearance.h"
#include "pathformer/tasks/task_builder.h"
#include "pathformer/trajectory/trajectory_timer.h"

namespace pathformer::rt {

void Daemon::WorkerLoop() {
  while (!shutdown_) {
    TaskMsg task;
    {
      std::unique_lock<std::mutex> lock(m_);
      cv_.wait_for(lock, std::chrono::milliseconds(100), [&] {
        return shutdown_ || (!queue_.empty() && !estop_ && !stale_);
      });
      if (shutdown_ || queue_.empty() || estop_ || stale_) continue;
      task = queue_.front();
      queue_.pop_front();
      current_request_ = task.request_id;
      last_request_ = task.request_id;
      worker_state_ = State::kPlanning;
      preempt_ = false;
    }
    HandleRequest(task);
    {
      std::lock_guard<std::mutex> lock(m_);
      current_request_ = 0;
      worker_state_ = State::kIdle;
    }
  }
}

Status Daemon::BuildTask(const TaskMsg& task, const MapSnapshot& map, const JointStateMsg& js, TaskRequest* out,
                         std::vector<DetectionMsg>* dets_out, std::vector<uint8_t>* carved_free) {
  std::string text = task.instruction;
  char buf[128];
  const Eigen::Vector3d& t = task.target_mm;
  switch (task.primitive) {
    case kPrimReach:
      std::snprintf(buf, sizeof(buf), "reach %.3f %.3f %.3f", t.x(), t.y(), t.z());
      text = buf;
      break;
    case kPrimPick: text = "pick " + task.instruction; break;
    case kPrimPlace:
      std::snprintf(buf, sizeof(buf), "place at %.3f %.3f %.3f", t.x(), t.y(), t.z());
      text = buf;
      break;
    case kPrimPickPlace:
      std::snprintf(buf, sizeof(buf), " > place at %.3f %.3f %.3f", t.x(), t.y(), t.z());
      text = "pick " + task.instruction + buf;
      break;
    default: break;
  }
  Instruction ins;
  Status s = ParseInstruction(text, &ins);
  if (!s.ok()) return s;
  if (tabletop_) {
    // Own perception reports an object only after it was seen consistently (a few frames): a task
    // right after start-up waits for that (at most 3 map_wait_s: the map integration shares the
    // thread and sets the frame rate), not for ever.
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                              std::chrono::duration<double>(3.0 * cfg_.daemon.map_wait_s));
    while (tabletop_frames_.load() < kPerceptionWarmupFrames && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  {
    std::lock_guard<std::mutex> lock(m_);
    *dets_out = dets_;
  }
  std::vector<Detection> dets;
  for (const DetectionMsg& d : *dets_out) {
    dets.push_back({d.label, {d.position_m.x(), d.position_m.y(), d.position_m.z()},
                    {d.size_m.x(), d.size_m.y(), d.size_m.z()}, d.confidence, d.colour});
  }
  Cell start;
  MotionPlanner probe(policy_->info().lattice, nullptr, astar_.get(), ik_.get(), checker_.get(), timer_.get(), {});
  Eigen::Vector3d p_tcp;
  if (!(s = probe.CellOfJoints(js.q, &start, &p_tcp)).ok()) return s;
  {
    // The arm may rest next to an obstacle (after a grasp, or an aborted task): ground from the
    // nearest free cell, as the motion planner starts from it.
    const LatticeSpec& spec = policy_->info().lattice;
    double best = 1e9;
    const Cell c0 = start;
    for (int dx = -2; dx <= 2; ++dx)
      for (int dy = -2; dy <= 2; ++dy)
        for (int dz = -2; dz <= 2; ++dz) {
          const Cell c{c0[0] + dx, c0[1] + dy, c0[2] + dz};
          if (!spec.in_bounds(c) || (*map.free)[spec.flat(c)] == 0) continue;
          const double d = (spec.resolution_m * Eigen::Vector3d(c[0], c[1], c[2]) - p_tcp).norm();
          if (d < best) {
            best = d;
            start = c;
          }
        }
  }
  // Depth noise on an object's top face and a container's floor reaches into the next cell up,
  // where the lattice rule puts the grasp / place cell. The detections say where the surfaces
  // are: the columns above the objects the task touches are carved free again (Omega only).
  std::vector<uint8_t> free = *map.free;
  const LatticeSpec& spec = policy_->info().lattice;
  const double res = spec.resolution_m;
  for (const Primitive& p : ins.steps) {
    const std::string label = p.kind == PrimitiveKind::kPick ? p.object : p.destination;
    if (label.empty()) continue;
    for (const Detection& d : dets) {
      if (CanonicalLabel(d.label) != label && d.label != label) continue;
      const bool container = d.label == "container";
      const double top = d.position_m[2] + d.size_m[2] / 2;
      const int z0 = container ? 1 : static_cast<int>(std::ceil((top - res / 2) / res - 1e-9)) + 1;
      const int shrink = container ? 1 : 0;
      const int x0 = static_cast<int>(std::lround((d.position_m[0] - d.size_m[0] / 2) / res)) + shrink;
      const int x1 = static_cast<int>(std::lround((d.position_m[0] + d.size_m[0] / 2) / res)) - shrink;
      const int y0 = static_cast<int>(std::lround((d.position_m[1] - d.size_m[1] / 2) / res)) + shrink;
      const int y1 = static_cast<int>(std::lround((d.position_m[1] + d.size_m[1] / 2) / res)) - shrink;
      for (int x = x0; x <= x1; ++x)
        for (int y = y0; y <= y1; ++y)
          for (int z = z0; z <= z0 + 10; ++z) {
            const Cell c{x, y, z};
            if (spec.in_bounds(c) && omega_[spec.flat(c)]) free[spec.flat(c)] = 1;
          }
    }
  }
  // The task-waypoint rule travels with the model (metadata "task_config"); defaults otherwise.
  TaskBuilderConfig builder_config;
  if (policy_ && !policy_->info().task_config_json.empty()) {
    Status tc = TaskBuilder::ConfigFromMetadata(policy_->info().task_config_json, &builder_config);
    if (!tc.ok()) return tc;
  }
  TaskBuilder builder(spec, builder_config);
  // What a set-down object must not overlap also includes the arm's own base (the map never
  // shows it: the camera's view of the arm is filtered, and Omega only keeps the TCP away).
  std::vector<uint8_t> occupied;
  if (map.occupied) {
    occupied = *map.occupied;
    if (self_kinematics_ && self_kinematics_->num_links() > 0) {
      for (const LinkShape& sh : self_kinematics_->links()[0].shapes) {
        Eigen::Vector3d half = sh.type == LinkShape::Type::kBox ? Eigen::Vector3d(sh.size_m / 2)
                               : sh.type == LinkShape::Type::kCylinder
                                   ? Eigen::Vector3d(sh.radius_m, sh.radius_m, sh.length_m / 2)
                                   : Eigen::Vector3d::Constant(sh.radius_m);
        half = sh.T_link_shape.linear().cwiseAbs() * half;  // the axis-aligned box around it
        const Eigen::Vector3d c = sh.T_link_shape.translation();
        int lo[3], hi[3];
        for (int k = 0; k < 3; ++k) {  // cells whose cube overlaps it
          lo[k] = static_cast<int>(std::floor((c[k] - half[k]) / res + 0.5));
          hi[k] = static_cast<int>(std::ceil((c[k] + half[k]) / res - 0.5));
        }
        for (int x = lo[0]; x <= hi[0]; ++x)
          for (int y = lo[1]; y <= hi[1]; ++y)
            for (int z = std::max(lo[2], spec.z_min); z <= hi[2]; ++z)
              if (spec.in_bounds({x, y, z})) occupied[spec.flat({x, y, z})] = 1;
      }
    }
  }
  // Place spots where the arm stands free on this map (the mask decides on the checker's map).
  struct ArmCells : CellFilter {
    ArmLatticeMask* mask = nullptr;
    bool Allowed(int flat) override { return mask->CellAllowed(flat); }
  } arm_cells;
  arm_cells.mask = arm_mask_.get();
  const bool arm_ok = arm_mask_ && map.tree && checker_->SetEnvironment(map.tree, map_->T_base_map()).ok();
  // What the gripper holds as the daemon believes it (its perceived grasp, or the oracle's).
  s = builder.Build(ins, dets, free, start, HeldLabel(), out, map.occupied ? &occupied : nullptr,
                    arm_ok ? &arm_cells : nullptr);
  if (s.ok()) *carved_free = std::move(free);
  return s;
}

Status Daemon::SetPayload(const TaskRequest& req, const MapSnapshot& map, PayloadClearance* out) {
  if (!map.occupied) return FailedPrecondition("payload clearance: no map yet");
  JointStateMsg js;
  Eigen::Isometry3d T;
  if (!JointState(&js, nullptr) || !model_->Forward(js.q, &T).ok()) return FailedPrecondition("payload clearance: no joint state");
  const LatticeSpec& spec = policy_->info().lattice;
  const double r = spec.resolution_m;
  const Eigen::Vector2d tcp_xy = T.translation().head<2>();
  std::vector<std::array<int, 2>> exempt{{static_cast<int>(std::lround(tcp_xy.x() / r)),
                                          static_cast<int>(std::lround(tcp_xy.y() / r))}};
  // Every task waypoint's column: the pick's (approach, grasp, lift; a slip shifts the ones after
  // the grasp) and the place's (hover, release, retreat).
  Eigen::Vector2d grasp_xy = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  Cell grasp{};
  for (const Waypoint& w : req.waypoints) {
    exempt.push_back({w.cell[0], w.cell[1]});
    if (w.action == "grasp") {
      grasp_xy = r * Eigen::Vector2d(w.cell[0], w.cell[1]);
      grasp = w.cell;
    }
  }
  std::vector<uint8_t> obstacles = *map.occupied;
  if (grasp_xy.allFinite()) {
    // Where the carried object stood: the map keeps those cells occupied while the gripper is
    // over them (the held-object filter drops the returns there), but nothing is there now.
    const Payload& pl = req.payload;
    for (int x = grasp[0] - pl.rx_cells - 1; x <= grasp[0] + pl.rx_cells + 1; ++x)
      for (int y = grasp[1] - pl.ry_cells - 1; y <= grasp[1] + pl.ry_cells + 1; ++y)
        for (int z = spec.z_min; z < grasp[2]; ++z)
          if (spec.in_bounds({x, y, z})) obstacles[spec.flat({x, y, z})] = 0;
  }
  std::vector<DetectionMsg> dets;
  {
    std::lock_guard<std::mutex> lock(m_);
    dets = dets_;
  }
  for (const DetectionMsg& d : dets) {
    if (d.label == "container" || !(d.confidence >= TaskBuilderConfig().min_confidence)) continue;
    const Eigen::Vector2d xy = d.position_m.head<2>();
    // The carried object: in the gripper, or its track still kept where it stood.
    if ((xy - tcp_xy).norm() < 0.08) continue;
    if (!req.target_label.empty() && CanonicalLabel(d.label) == CanonicalLabel(req.target_label) &&
        grasp_xy.allFinite() && (xy - grasp_xy).norm() < 0.05)
      continue;
    MarkBoxCells({d.position_m.x(), d.position_m.y(), d.position_m.z()}, {d.size_m.x(), d.size_m.y(), d.size_m.z()}, spec,
                 &obstacles);
  }
  return out->Set(obstacles, req.payload, exempt);
}

Status Daemon::PlanFrom(const std::vector<uint8_t>& free, const std::shared_ptr<const octomap::OcTree>& tree,
                        const Vec6& q, const TaskRequest& req, int first_waypoint, const TaskMsg& task,
                        MotionPlan* plan) {
  LatticeDecoder* dec = decoders_[0].get();
  if (task.beam) {
    const int w = std::clamp(task.beam_width, 1, cfg_.daemon.max_beam_width);
    auto& slot = decoders_[w];
    if (!slot) {
      slot = std::make_unique<LatticeDecoder>(policy_.get(), RuntimeDecoderConfig(LatticeDecoder::Mode::kBeam, w));
    }
    dec = slot.get();
  } else if (task.wide_beam) {
    dec = wide_decoder_.get();
  }
  Status s = checker_->SetEnvironment(tree, map_->T_base_map());
  if (!s.ok()) return s;
  MotionPlanner::Config mc;
  mc.tcp_tolerance_m = cfg_.daemon.tcp_tolerance_m;
  mc.exact_step_m = cfg_.daemon.exact_step_m;
  mc.lattice.detour_ratio = cfg_.daemon.detour_retry_ratio;
  mc.smooth_path = cfg_.daemon.smooth_path;
  MotionPlanner planner(policy_->info().lattice, dec, astar_.get(), ik_.get(), checker_.get(), timer_.get(), mc);
  planner.SetJointFallback(joint_.get(), &omega_);
  planner.SetArmMask(arm_mask_.get());
  if (!task.beam) planner.SetRetryDecoder(retry_decoder_.get());
  MotionFailure f;
  s = first_waypoint == 0 ? planner.Plan(free, q, req, plan, &f) : planner.Replan(free, q, req, first_waypoint, plan, &f);
  if (!s.ok()) return Status(s.code(), std::string(MotionFailureName(f.kind)) + ": " + s.message());
  // Geofence: every lattice cell of the plan is inside Omega.
  const LatticeSpec& spec = policy_->info().lattice;
  for (const Cell& c : plan->lattice_path) {
    if (!spec.in_bounds(c) || omega_[spec.flat(c)] == 0) {
      plan->segments.clear();
      return OutOfRange("geofence: plan leaves Omega at cell (" + std::to_string(c[0]) + ", " +
                        std::to_string(c[1]) + ", " + std::to_string(c[2]) + ")");
    }
  }
  LogLine("info", "plan").kv("request", task.request_id).kv("cells", plan->lattice_path.size())
      .kv("segments", plan->segments.size()).kv("model_success", plan->model_success)
      .kv("beam_retry", plan->used_retry).kv("detour_retry", plan->detour_retry)
      .kv("detour_retry_kept", plan->detour_retry_kept)
      .kv("used_fallback", plan->used_fallback).kv("repairs", plan->collision_repairs)
      .kv("joint_fallback_segments", plan->joint_fallback_segments)
      .kv("decode_ms", plan->decode_ms).kv("ik_ms", plan->ik_ms).kv("collision_ms", plan->collision_ms)
      .kv("duration_s", plan->duration_s());
  return Status::Ok();
}

void Daemon::PublishPlan(int64_t request_id, const MotionPlan& plan) {
  PlanOut p;
  p.request_id = request_id;
  p.used_fallback = plan.used_fallback;
  for (size_t i = 0; i < plan.lattice_path.size() && i < 8000; ++i) {
    p.cells.push_back(plan.lattice_path[i]);
    const int ph = plan.lattice_phases[i];
    p.phases.push_back(ph >= 0 && ph < static_cast<int>(kPhaseNames.size()) ? kPhaseNames[ph] : "reach");
  }
  for (const Eigen::Vector3d& w : plan.TcpWaypoints()) {
    if (p.waypoints_m.size() >= 8000) break;
    p.waypoints_m.push_back(w);
  }
  std::vector<uint8_t> bytes;
  const Status s = EncodePlan(p, &bytes);
  if (s.ok()) {
    bus_.Publish(cfg_.channels.plan, bytes);
  } else {
    LogLine("warn", "plan_not_published").str("error", s.message());
  }
}

}  // namespace pathformer::rt
