#include "pathformer/planning/motion_planner.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <limits>

#include "pathformer/common/stopwatch.h"

namespace pathformer {

const char* MotionFailureName(MotionFailure::Kind kind) {
  switch (kind) {
    case MotionFailure::Kind::kNone: return "none";
    case MotionFailure::Kind::kInvalidRequest: return "invalid_request";
    case MotionFailure::Kind::kStartNotFree: return "start_not_free";
    case MotionFailure::Kind::kUnreachableGoal: return "unreachable_goal";
    case MotionFailure::Kind::kNoIk: return "no_ik";
    case MotionFailure::Kind::kCollision: return "collision";
    case MotionFailure::Kind::kTiming: return "timing";
  }
  return "unknown";
}

double MotionPlan::duration_s() const {
  double d = 0.0;
  for (const MotionSegment& s : segments) d += s.trajectory.duration_s;
  return d;
}

int MotionPlan::num_samples() const {
  int n = 0;
  for (const MotionSegment& s : segments) n += static_cast<int>(s.trajectory.size());
  return n;
}

std::vector<Eigen::Vector3d> MotionPlan::TcpWaypoints() const {
  std::vector<Eigen::Vector3d> out;
  for (const MotionSegment& s : segments) {
    for (size_t i = out.empty() ? 0 : 1; i < s.tcp_m.size(); ++i) out.push_back(s.tcp_m[i]);
  }
  return out;
}

MotionPlanner::MotionPlanner(const LatticeSpec& lattice, LatticeDecoder* decoder, AStarPlanner* astar,
                             IkSolver* ik, CollisionChecker* collision, const TrajectoryTimer* timer,
                             const Config& config)
    : lattice_(lattice), decoder_(decoder), astar_(astar), ik_(ik), collision_(collision),
      timer_(timer), config_(config), smoother_(lattice, config.smoother) {
  if (config_.bounded_collision_check && collision_ != nullptr) {
    init_status_ = BoundedPathChecker::Create(collision_, config_.bounded_check, &bounded_);
  }
}

Status MotionPlanner::CheckPolyline(const std::vector<Vector6d>& q, bool samples, PathReport* rep) {
  if (bounded_) return bounded_->CheckSampledPath(q, rep);
  return samples ? collision_->CheckSampledPath(q, rep) : collision_->CheckPath(q, rep);
}

Eigen::Vector3d MotionPlanner::CellCentre(const Cell& c) const {
  return lattice_.resolution_m * Eigen::Vector3d(c[0], c[1], c[2]);
}

Status MotionPlanner::CellOfJoints(const Vector6d& q, Cell* cell, Eigen::Vector3d* p_tcp_m) const {
  Eigen::Isometry3d T;
  Status s = ik_->model().Forward(q, &T);
  if (!s.ok()) return s;
  const Eigen::Vector3d p = T.translation();
  for (int a = 0; a < 3; ++a) (*cell)[a] = static_cast<int>(std::lround(p[a] / lattice_.resolution_m));
  if (p_tcp_m != nullptr) *p_tcp_m = p;
  return Status::Ok();
}

Status MotionPlanner::FindStartCell(const std::vector<uint8_t>& free, const Eigen::Vector3d& p_tcp,
                                    Cell* start) const {
  Cell c0;
  for (int a = 0; a < 3; ++a) c0[a] = static_cast<int>(std::lround(p_tcp[a] / lattice_.resolution_m));
  double best = std::numeric_limits<double>::infinity();
  const int r = config_.start_search_cells;
  for (int dx = -r; dx <= r; ++dx) {
    for (int dy = -r; dy <= r; ++dy) {
      for (int dz = -r; dz <= r; ++dz) {
        const Cell c{c0[0] + dx, c0[1] + dy, c0[2] + dz};
        if (!lattice_.in_bounds(c) || free[lattice_.flat(c)] == 0) continue;
        const double d = (CellCentre(c) - p_tcp).norm();
        if (d < best) {
          best = d;
          *start = c;
        }
      }
    }
  }
  if (!std::isfinite(best)) {
    return NoSolution("no free lattice cell within " + std::to_string(r) + " cells of the TCP at " +
                      CellText(c0));
  }
  return Status::Ok();
}

void MotionPlanner::AppendLine(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double step,
                               std::vector<Eigen::Vector3d>* out) {
  const double len = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(len / std::max(step, 1e-4))));
  for (int i = 1; i <= n; ++i) out->push_back(a + (b - a) * (static_cast<double>(i) / n));
}

Status MotionPlanner::SolveChain(const std::vector<Eigen::Vector3d>& tcp, const Vector6d& seed,
                                 int index_offset, std::vector<Vector6d>* q, double* max_err,
                                 MotionFailure* failure) {
  Vector6d prev = seed;
  for (size_t i = 0; i < tcp.size(); ++i) {
    Vector6d sol;
    IkSolver::Report rep;
    Status s = ik_->SolveToolDown(tcp[i], prev, &sol, &rep);
    if (s.ok() && rep.pos_err_m > config_.tcp_tolerance_m) {
      s = NoSolution("TCP error " + std::to_string(rep.pos_err_m * 1e3) + " mm");
    }
    if (!s.ok()) {
      failure->kind = MotionFailure::Kind::kNoIk;
      failure->index = index_offset + static_cast<int>(i);
      char buf[160];
      std::snprintf(buf, sizeof(buf), "no IK at waypoint %d (%.1f, %.1f, %.1f) mm: ", failure->index,
                    tcp[i].x() * 1e3, tcp[i].y() * 1e3, tcp[i].z() * 1e3);
      failure->detail = buf + s.message();
      return NoSolution(failure->detail);
    }
    *max_err = std::max(*max_err, rep.pos_err_m);
    q->push_back(sol);
    prev = sol;
  }
  return Status::Ok();
}

Status MotionPlanner::Replan(const std::vector<uint8_t>& free, const Vector6d& q_current,
                             const TaskRequest& request, int first_waypoint, MotionPlan* plan,
                             MotionFailure* failure) {
  const int n = static_cast<int>(request.waypoints.size());
  if (first_waypoint < 0 || first_waypoint >= n) {
    MotionFailure local;
    MotionFailure* f = failure != nullptr ? failure : &local;
    f->kind = MotionFailure::Kind::kInvalidRequest;
    f->detail = "replan from waypoint " + std::to_string(first_waypoint) + " of " + std::to_string(n);
    return InvalidArgument(f->detail);
  }
  TaskRequest rest = request;
  rest.waypoints.erase(rest.waypoints.begin(), rest.waypoints.begin() + first_waypoint);
  Status s = Plan(free, q_current, rest, plan, failure);
  if (s.ok()) {
    for (MotionSegment& seg : plan->segments) seg.task_waypoint += first_waypoint;
  }
  return s;
}

Status MotionPlanner::Plan(const std::vector<uint8_t>& free, const Vector6d& q_current,
                           const TaskRequest& request, MotionPlan* plan, MotionFailure* failure_out) {
  const Status s = PlanImpl(free, q_current, request, plan, failure_out);
  if (!s.ok()) plan->segments.clear();  // never hand out part of a failed plan
  return s;
}


namespace {

// Adds one attempt's costs and flags to the plan's totals, and writes the totals back into the
// attempt's plan (the one returned): every figure covers all attempts, not only the last.
void Accumulate(MotionPlan* totals, MotionPlan* plan) {
  totals->decode_ms += plan->decode_ms;
  totals->astar_ms += plan->astar_ms;
  totals->ik_ms += plan->ik_ms;
  totals->collision_ms += plan->collision_ms;
  totals->timing_ms += plan->timing_ms;
  totals->configurations_checked += plan->configurations_checked;
  totals->joint_ms += plan->joint_ms;
  totals->segments_reused += plan->segments_reused;
  totals->smoothing_fallbacks += plan->smoothing_fallbacks;
  totals->smooth_ms += plan->smooth_ms;
  totals->used_retry = totals->used_retry || plan->used_retry;
  totals->detour_retry = totals->detour_retry || plan->detour_retry;
  totals->detour_retry_kept = totals->detour_retry_kept || plan->detour_retry_kept;
  plan->decode_ms = totals->decode_ms;
  plan->astar_ms = totals->astar_ms;
  plan->ik_ms = totals->ik_ms;
  plan->collision_ms = totals->collision_ms;
  plan->timing_ms = totals->timing_ms;
  plan->configurations_checked = totals->configurations_checked;
  plan->joint_ms = totals->joint_ms;
  plan->segments_reused = totals->segments_reused;
  plan->smoothing_fallbacks = totals->smoothing_fallbacks;
  plan->smooth_ms = totals->smooth_ms;
  plan->used_retry = totals->used_retry;
  plan->detour_retry = totals->detour_retry;
  plan->detour_retry_kept = totals->detour_retry_kept;
}

}  // namespace

Status MotionPlanner::PlanImpl(const std::vector<uint8_t>& free, const Vector6d& q_current,
                               const TaskRequest& request, MotionPlan* plan, MotionFailure* failure_out) {
  MotionFailure local;
  MotionFailure* failure = failure_out != nullptr ? failure_out : &local;
  if (!init_status_.ok()) {
    *failure = MotionFailure();
    failure->kind = MotionFailure::Kind::kInvalidRequest;
    failure->detail = "motion planner: " + init_status_.message();
    return InvalidArgument(failure->detail);
  }
  if (arm_mask_ == nullptr || static_cast<int>(free.size()) != lattice_.num_cells()) {
    return PlanOnMask(free, q_current, request, plan, failure);
  }
  // The arm-aware mask: cells where the arm body collides are not offered to the decoder or A*
  // (asked lazily, cell by cell, as they meet them). The task waypoints stay (a waypoint whose
  // posture collides is the joint-space pass's to handle) and so does the start cell.
  arm_filter_.mask = arm_mask_;
  arm_filter_.max_checks = config_.arm_mask_max_checks;
  arm_filter_.keep.clear();
  for (const Waypoint& w : request.waypoints) {
    if (lattice_.in_bounds(w.cell)) arm_filter_.keep.push_back(lattice_.flat(w.cell));
  }
  {
    Cell start;
    Eigen::Vector3d p_tcp;
    if (CellOfJoints(q_current, &start, &p_tcp).ok() && FindStartCell(free, p_tcp, &start).ok()) {
      arm_filter_.keep.push_back(lattice_.flat(start));
    }
  }
  arm_mask_->ResetCounters();
  filter_ = &arm_filter_;
  Status s = PlanOnMask(free, q_current, request, plan, failure);
  filter_ = nullptr;
  plan->arm_mask_ms = arm_mask_->lazy_ms();
  plan->arm_mask_checks = arm_mask_->lazy_checks();
  if (s.ok() || failure->kind == MotionFailure::Kind::kInvalidRequest) return s;
  // The mask may be stricter than the arm needs (the posture along the path can differ from the
  // cell's) or seal a waypoint off: the plan on the free mask alone, as without it.
  MotionPlan masked = std::move(*plan);
  s = PlanOnMask(free, q_current, request, plan, failure);
  plan->attempt_log.insert(plan->attempt_log.begin(), masked.attempt_log.begin(), masked.attempt_log.end());
  plan->attempt_log.insert(plan->attempt_log.begin() + static_cast<long>(masked.attempt_log.size()),
                           "arm mask: no plan; planned on the free mask alone");
  plan->arm_mask_ms = masked.arm_mask_ms;
  plan->arm_mask_checks = masked.arm_mask_checks;
  plan->arm_mask_relaxed = true;
  plan->first_path_collided = masked.first_path_collided;
  plan->decode_ms += masked.decode_ms;
  plan->astar_ms += masked.astar_ms;
  plan->ik_ms += masked.ik_ms;
  plan->collision_ms += masked.collision_ms;
  plan->timing_ms += masked.timing_ms;
  plan->joint_ms += masked.joint_ms;
  plan->configurations_checked += masked.configurations_checked;
  plan->smoothing_fallbacks += masked.smoothing_fallbacks;
  plan->smooth_ms += masked.smooth_ms;
  plan->collision_repairs += masked.collision_repairs;
  return s;
}

bool MotionPlanner::ArmFilter::Allowed(int flat) {
  for (int k : keep) {
    if (k == flat) return true;
  }
  return mask->lazy_checks() < max_checks ? mask->CellAllowed(flat) : mask->CellAllowedIfKnown(flat);
}

Status MotionPlanner::PlanOnMask(const std::vector<uint8_t>& free, const Vector6d& q_current,
                                 const TaskRequest& request, MotionPlan* plan, MotionFailure* failure) {
  checked_.clear();  // the environment may have changed since the last plan
  // The lattice mask knows the TCP's clearance only, not the arm's body: when the check finds the
  // arm hitting something, the cells of that step are blocked and the stretch of the path around
  // them re-routed (a local repair; Config::max_collision_repairs).
  std::vector<uint8_t> work;
  const std::vector<uint8_t>* mask = &free;
  std::vector<Cell> keep;  // never blocked: the task waypoints
  for (const Waypoint& w : request.waypoints) keep.push_back(w.cell);
  MotionPlan totals;
  std::vector<std::string> log;
  Status first_collision;
  MotionFailure first_failure;
  const bool can_fall_back = joint_ != nullptr && config_.joint_fallback;
  bool joint_pass = false;
  bool global_astar_done = false;
  std::vector<Cell> path;  // the lattice path to follow from the second attempt on
  bool have_path = false;
  int model_prefix = 0;
  int local_repairs = 0;
  int streak = 0, streak_step = -1;  // consecutive local repairs around the same stretch
  int local_in_row = 0;              // local repairs since the last whole-path plan
  LatticeDecoder* const decoder = decoder_;
  // The cells of the colliding steps alone (no contact cylinders): the mask tried when the
  // cylinders seal a waypoint off.
  std::vector<uint8_t> steps_only;
  for (int attempt = 0;; ++attempt) {
    Status s = Attempt(*mask, q_current, request, joint_pass, have_path ? &path : nullptr, plan, failure);
    decoder_ = decoder;
    if (attempt == 0) {
      model_prefix = plan->model_prefix_len;
    } else {
      // A repaired path is the model's up to its first re-routed cell; A* made the rest.
      plan->model_success = false;
      plan->used_fallback = true;
      plan->model_prefix_len = model_prefix;
    }
    if (!s.ok() && failure->kind == MotionFailure::Kind::kCollision && first_collision.ok()) {
      first_collision = s;
      first_failure = *failure;
      if (attempt == 0) totals.first_path_collided = true;
    }
    // Repairs that end without a path report the collision that started them.
    if (!s.ok() && failure->kind != MotionFailure::Kind::kCollision && !first_collision.ok()) {
      s = first_collision;
      *failure = first_failure;
    }
    Accumulate(&totals, plan);
    plan->collision_repairs = attempt - (joint_pass ? 1 : 0);
    plan->first_path_collided = totals.first_path_collided;
    plan->local_repairs = local_repairs;
    if (s.ok()) {
      plan->attempt_log = std::move(log);
      return s;
    }
    const bool collided = failure->kind == MotionFailure::Kind::kCollision;
    const bool timing = failure->kind == MotionFailure::Kind::kTiming;
    std::string line = std::string(MotionFailureName(failure->kind)) + ": " + failure->detail;
    auto joint_fallback = [&](const char* why) {
      log.push_back(line + ": " + why + "; joint-space pass");
      joint_pass = true;
      mask = &free;
    };
    if (joint_pass || (!collided && !timing)) {  // the joint-space pass failed too, or no repair applies
      log.push_back(line);
      plan->attempt_log = std::move(log);
      return s;
    }
    if (!plan->lattice_path.empty()) {
      path = plan->lattice_path;  // what the next attempt repairs (or the joint pass follows)
      have_path = true;
    }
    auto last_resort = [&](const char* why) {
      if (!can_fall_back) {
        log.push_back(line + ": " + why);
        plan->attempt_log = std::move(log);
        return false;
      }
      joint_fallback(why);
      return true;
    };
    if (timing || attempt >= config_.max_collision_repairs || !have_path) {
      if (!last_resort(timing ? "the spline leaves the limits" : "repairs exhausted")) return s;
      continue;
    }
    {
      MotionFailure steps = *failure;
      steps.contact_cells.clear();
      BlockAround(steps, keep, plan->start_cell, free, &steps_only);
    }
    if (BlockAround(*failure, keep, plan->start_cell, free, &work) == 0) {
      // The collision is at a waypoint itself: nothing to route around.
      if (!last_resort("the collision is at a task waypoint")) return s;
      continue;
    }
    mask = &work;
    if (local_in_row >= config_.local_repairs_before_replan) {
      // The stretch keeps colliding after its local repairs: the whole path once more on the
      // blocked mask, by A* (the model on a repaired mask costs a decode, and a failed greedy
      // decode there the retry beam: the plan's tail).
      local_in_row = 0;
      streak = 0;
      streak_step = -1;
      have_path = false;
      decoder_ = nullptr;
      log.push_back(line + ": whole-path re-plan on the blocked mask");
      continue;
    }
    const int step = failure->lattice_step;
    streak = (streak_step >= 0 && std::abs(step - streak_step) <= config_.repair_window_cells) ? streak + 1 : 0;
    streak_step = step;
    const int width = config_.repair_window_cells << std::min(streak, 4);
    std::vector<Cell> spliced;
    int changed = 0;
    const auto t_a = std::chrono::steady_clock::now();
    Status r = step >= 0 ? SpliceAround(work, request, path, step, width, &spliced, &changed)
                         : NoSolution("no step to repair");
    if (r.ok()) {
      totals.astar_ms += MsSince(t_a);
      path = std::move(spliced);
      model_prefix = std::min(model_prefix, std::max(0, changed - 1));
      ++local_repairs;
      ++local_in_row;
      log.push_back(line + ": local repair, window " + std::to_string(width));
      continue;
    }
    if (!global_astar_done) {
      // No way around within the window: the whole lattice path by A* on the blocked mask.
      global_astar_done = true;
      std::vector<Cell> waypoints(keep);
      std::vector<Cell> rest;
      r = astar_->PlanThrough(work, plan->start_cell, waypoints, &rest, filter_);
      totals.astar_ms += MsSince(t_a);
      if (r.ok()) {
        path.assign(1, plan->start_cell);
        path.insert(path.end(), rest.begin(), rest.end());
        model_prefix = 0;
        local_in_row = 0;
        log.push_back(line + ": no local way; lattice A* on the blocked mask");
        continue;
      }
    }
    if (step >= 0 && SpliceAround(steps_only, request, path, step, width, &spliced, &changed).ok()) {
      // The contact cylinders sealed the way: around the colliding steps alone.
      totals.astar_ms += MsSince(t_a);
      work = steps_only;
      path = std::move(spliced);
      model_prefix = std::min(model_prefix, std::max(0, changed - 1));
      ++local_repairs;
      ++local_in_row;
      log.push_back(line + ": local repair around the steps alone, window " + std::to_string(width));
      continue;
    }
    totals.astar_ms += MsSince(t_a);
    if (!last_resort("no lattice path around the blocked cells")) return s;
  }
}

}  // namespace pathformer
