// MotionPlanner::Attempt: one plan over one free mask, from the lattice path to the timed,
// checked segments (motion_planner.cc runs the attempts and repairs between them).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>

#include "pathformer/common/stopwatch.h"
#include "pathformer/planning/motion_planner.h"

namespace pathformer {

Status MotionPlanner::TimeAndCheck(MotionSegment* seg, MotionPlan* plan, PathReport* rep, int* step) {
  Status s;
  if (!config_.check_timed_samples) {
    const auto t_c = std::chrono::steady_clock::now();
    s = CheckPolyline(seg->q, false, rep);
    plan->collision_ms += MsSince(t_c);
    plan->configurations_checked += rep->num_configurations_checked;
    if (!s.ok()) {
      *step = rep->segment_index;
      return s;
    }
  }
  const auto t_t = std::chrono::steady_clock::now();
  s = timer_->Time(seg->q, &seg->trajectory);
  plan->timing_ms += MsSince(t_t);
  if (!s.ok()) return s.code() == StatusCode::kCollision ? Internal(s.message()) : s;
  plan->max_deviation_rad = std::max(plan->max_deviation_rad, seg->trajectory.max_deviation_rad);
  if (!config_.check_timed_samples || seg->trajectory.size() == 0) return Status::Ok();
  const auto t_c = std::chrono::steady_clock::now();
  s = CheckPolyline(seg->trajectory.q, true, rep);
  plan->collision_ms += MsSince(t_c);
  plan->configurations_checked += rep->num_configurations_checked;
  if (!s.ok()) {
    // The waypoint step k the colliding sample lies on: waypoint_t_s[k] <= t < [k + 1].
    const double t = seg->trajectory.t_s[std::max(rep->segment_index, 0)];
    const int n_wp = static_cast<int>(seg->trajectory.waypoint_t_s.size());
    int k = 0;
    while (k + 2 < n_wp && seg->trajectory.waypoint_t_s[k + 1] <= t) ++k;
    *step = k;
  }
  return s;
}

Status MotionPlanner::TimeAndCheckCached(int segment, MotionSegment* seg, MotionPlan* plan, PathReport* rep,
                                         int* step) {
  if (segment < static_cast<int>(checked_.size()) && checked_[segment].q == seg->q) {
    // Bit-identical joint waypoints (the IK chain is deterministic): the same spline and verdict.
    const CheckedSegment& c = checked_[segment];
    seg->trajectory = c.trajectory;
    *rep = c.report;
    *step = c.step;
    plan->max_deviation_rad = std::max(plan->max_deviation_rad, c.max_deviation_rad);
    ++plan->segments_reused;
    return c.status;
  }
  const Status s = TimeAndCheck(seg, plan, rep, step);
  if (segment >= static_cast<int>(checked_.size())) checked_.resize(segment + 1);
  CheckedSegment& c = checked_[segment];
  c.q = seg->q;
  c.trajectory = seg->trajectory;
  c.status = s;
  c.report = *rep;
  c.step = *step;
  c.max_deviation_rad = seg->trajectory.max_deviation_rad;
  return s;
}

Status MotionPlanner::LatticePath(const std::vector<uint8_t>& free, const TaskRequest& request, MotionPlan* plan,
                                  MotionFailure* failure) {
  DecodeRequest dreq;
  dreq.free = &free;
  dreq.start = plan->start_cell;
  for (const Waypoint& w : request.waypoints) {
    dreq.waypoints.push_back(w.cell);
    dreq.phases.push_back(w.phase);
  }
  dreq.task = request.task_id;
  dreq.allowed = filter_;
  // Under the arm mask a greedy decode that meets refused moves may wander to t_max (hundreds of
  // policy calls); it stops at twice the waypoints' L1 length + arm_mask_greedy_extra_steps, and
  // A* completes what it reached.
  if (filter_ != nullptr) dreq.max_steps = 2 * WaypointL1Cells(dreq) + config_.arm_mask_greedy_extra_steps;
  std::vector<Cell> path;
  Status s;
  if (decoder_ != nullptr) {
    PlanResult pr;
    LatticeDecoder* retry = filter_ != nullptr && !config_.arm_mask_retry_beam ? nullptr : retry_;
    s = PlanLattice(decoder_, astar_, dreq, &pr, retry, config_.lattice);
    plan->decode_ms = pr.decode.wall_ms + pr.retry_decode.wall_ms;
    plan->used_retry = pr.used_retry;
    plan->detour_retry = pr.detour_retry;
    plan->detour_retry_kept = pr.detour_retry_kept;
    plan->astar_ms = pr.astar_ms;
    plan->used_fallback = pr.used_fallback;
    plan->model_success = pr.model_success;
    plan->model_prefix_len = pr.model_prefix_len;
    path = std::move(pr.path);
  } else {
    const auto t0 = std::chrono::steady_clock::now();
    s = astar_->PlanThrough(free, dreq.start, dreq.waypoints, &path, filter_);
    plan->astar_ms = MsSince(t0);
    plan->used_fallback = true;
  }
  if (!s.ok()) {
    failure->kind = s.code() == StatusCode::kNoSolution ? MotionFailure::Kind::kUnreachableGoal
                                                        : MotionFailure::Kind::kInvalidRequest;
    failure->detail = "lattice planning: " + s.message();
    return s.code() == StatusCode::kNoSolution ? NoSolution(failure->detail) : Status(s.code(), failure->detail);
  }
  plan->lattice_path.push_back(plan->start_cell);
  plan->lattice_path.insert(plan->lattice_path.end(), path.begin(), path.end());
  return Status::Ok();
}

Status MotionPlanner::Attempt(const std::vector<uint8_t>& free, const Vector6d& q_current,
                              const TaskRequest& request, bool joint_pass, const std::vector<Cell>* given_path,
                              MotionPlan* plan, MotionFailure* failure) {
  *failure = MotionFailure();
  *plan = MotionPlan();
  auto invalid = [&](const std::string& m) {
    failure->kind = MotionFailure::Kind::kInvalidRequest;
    failure->detail = m;
    return InvalidArgument(m);
  };
  if (astar_ == nullptr || ik_ == nullptr || collision_ == nullptr || timer_ == nullptr) {
    return invalid("motion planner built without A*, IK, collision checker or timer");
  }
  if (static_cast<int>(free.size()) != lattice_.num_cells()) return invalid("free mask has the wrong size");
  if (!q_current.allFinite()) return invalid("joint state is not finite");
  if (request.waypoints.empty()) return invalid("task has no waypoints");
  for (const Waypoint& w : request.waypoints) {
    if (!lattice_.in_bounds(w.cell)) return invalid("waypoint " + CellText(w.cell) + " is outside the lattice");
    if (w.action != "" && w.action != "grasp" && w.action != "release") {
      return invalid("unknown gripper action '" + w.action + "'");
    }
  }
  if (request.exact_target_m && !Eigen::Vector3d::Map(request.exact_target_m->data()).allFinite()) return invalid("exact target is not finite");

  // 1. Start cell from the measured TCP.
  Eigen::Vector3d p_tcp;
  Cell dummy;
  Status s = CellOfJoints(q_current, &dummy, &p_tcp);
  if (!s.ok()) return invalid(s.message());
  s = FindStartCell(free, p_tcp, &plan->start_cell);
  if (!s.ok()) {
    failure->kind = MotionFailure::Kind::kStartNotFree;
    failure->detail = s.message();
    return s;
  }

  // 2. Lattice path: the given one, or the model's with A* for what it does not reach.
  for (const Waypoint& w : request.waypoints) {
    if (free[lattice_.flat(w.cell)] == 0) {
      failure->kind = MotionFailure::Kind::kUnreachableGoal;
      failure->detail = "waypoint " + CellText(w.cell) + " is not a free workspace cell";
      return NoSolution(failure->detail);
    }
  }
  if (given_path != nullptr && !given_path->empty() && given_path->front() == plan->start_cell) {
    plan->lattice_path = *given_path;
  } else if (!(s = LatticePath(free, request, plan, failure)).ok()) {
    return s;
  }

  // 3. Where each task waypoint is reached along the path (in task order), and the phase of
  // every cell (that of the waypoint it heads to; the start takes the first).
  const int n_wp = static_cast<int>(request.waypoints.size());
  std::vector<int> reached_at(n_wp, -1);
  int wp = 0;
  for (int i = 0; i < static_cast<int>(plan->lattice_path.size()); ++i) {
    plan->lattice_phases.push_back(request.waypoints[std::min(wp, n_wp - 1)].phase);
    while (wp < n_wp && plan->lattice_path[i] == request.waypoints[wp].cell) reached_at[wp++] = i;
  }
  if (wp < n_wp) {
    failure->kind = MotionFailure::Kind::kUnreachableGoal;
    failure->detail = "lattice path misses waypoint " + std::to_string(wp);
    return Internal(failure->detail);
  }

  // 4. Legs: the lattice path between consecutive task waypoints, each smoothed (Config::
  // smooth_path) unless it failed smoothed in this attempt and went back to its cells (legs.raw).
  Legs legs;
  SmoothLegs(free, request, reached_at, plan, &legs);
  const bool used_fallback_before = plan->used_fallback;
  CartesianPath cp;
  for (;;) {
    plan->segments.clear();
    plan->joint_fallback_segments = 0;
    plan->used_fallback = used_fallback_before;
    plan->max_tcp_error_m = 0.0;
    *failure = MotionFailure();
    // Reverts the smoothed legs of the Cartesian waypoints [from, to] to their lattice cells; true
    // when there was one (the plan is then rebuilt from step 4b).
    auto revert = [&](int from, int to) {
      bool any = false;
      for (int i = std::max(from, 0); i <= to && i < static_cast<int>(cp.leg_of.size()); ++i) {
        const int k = cp.leg_of[i];
        if (k < 0 || !legs.smoothed[k] || legs.raw[k]) continue;
        legs.raw[k] = 1;
        ++plan->smoothing_fallbacks;
        any = true;
      }
      return any;
    };

    // 4b. Cartesian waypoints along the legs, smoothed or on their cells.
    CartesianWaypoints(*plan, p_tcp, request, legs, &cp, &plan->smoothed_legs);
    const std::vector<Eigen::Vector3d>& tcp = cp.tcp;
    const std::vector<int>& cell_of = cp.cell_of;
    const std::vector<Cell>& cell_at = cp.cell_at;

    // 5. Joint waypoints: q_current itself, then IK seeded by the previous solution.
    auto t_ik = std::chrono::steady_clock::now();
    std::vector<Vector6d> q{q_current};
    const std::vector<Eigen::Vector3d> to_solve(tcp.begin() + 1, tcp.end());
    s = SolveChain(to_solve, q_current, 1, &q, &plan->max_tcp_error_m, failure);
    plan->ik_ms += MsSince(t_ik);
    if (!s.ok()) {
      if (revert(failure->index, failure->index)) continue;  // a smoothed leg without IK
      return s;
    }

    // 6. Segments: split at the waypoints that carry a gripper action, and at the end.
    std::vector<std::pair<int, int>> splits;  // (last Cartesian index, task waypoint)
    const int n_pts = static_cast<int>(tcp.size());
    for (int k = 0; k < n_wp; ++k) {
      const bool last = k == n_wp - 1;
      if (request.waypoints[k].action.empty() && !last) continue;
      int end = n_pts - 1;
      if (!last) {
        end = 0;
        for (int i = 0; i < n_pts; ++i) {
          if (cell_of[i] <= reached_at[k]) end = i;
        }
      }
      if (!splits.empty() && end < splits.back().first) end = splits.back().first;
      splits.emplace_back(end, k);
    }
    int begin = 0;
    std::vector<int> seg_begin;
    for (const auto& [end, k] : splits) {
      seg_begin.push_back(begin);
      MotionSegment seg;
      for (int i = begin; i <= end; ++i) {
        seg.tcp_m.push_back(tcp[i]);
        seg.q.push_back(q[i]);
        seg.cells.push_back(cell_at[i]);
        seg.phases.push_back(plan->lattice_phases[cell_of[i]]);
      }
      seg.action = request.waypoints[k].action;
      seg.task_waypoint = k;
      plan->segments.push_back(std::move(seg));
      begin = end;
    }

    // 7. Timing and the dense joint-space collision check, per segment. In the joint-space pass a
    // segment that collides is re-planned by joint_ between its own end configurations.
    bool rebuild = false;
    for (int si = 0; si < static_cast<int>(plan->segments.size()); ++si) {
      MotionSegment& seg = plan->segments[si];
      if (seg.q.size() < 2) continue;
      auto collision = [&](const PathReport& rep, int step, const std::string& what) {
        failure->kind = MotionFailure::Kind::kCollision;
        failure->index = si;
        failure->detail = "collision on " + what + std::to_string(si) + " (step " + std::to_string(step) +
                          "): " + rep.collision.ToString();
        const int a = seg_begin[si] + std::max(step, 0);
        failure->cells = {plan->lattice_path[cell_of[a]],
                          plan->lattice_path[cell_of[std::min(a + 1, n_pts - 1)]]};
        failure->lattice_step = cell_of[a];
        const CollisionReport::Kind kind = rep.collision.kind;
        if (rep.collision.has_point && (kind == CollisionReport::Kind::kOctree || kind == CollisionReport::Kind::kBox)) {
          // The obstacle the mask did not show is at the contact, and a tool-down arm carries its
          // wrist and gripper above the TCP: every TCP cell below the contact, within the
          // horizontal distance the TCP had from it (plus a cell, at most
          // repair_contact_radius_m), would bring the same link into it again.
          Eigen::Vector3d p_tcp_hit = rep.collision.point_base_m;
          Cell unused;
          CellOfJoints(rep.q_collision, &unused, &p_tcp_hit);
          const Eigen::Vector3d& p_hit = rep.collision.point_base_m;
          const double res = lattice_.resolution_m;
          const double radius = std::min((p_hit - p_tcp_hit).head<2>().norm() + res, config_.repair_contact_radius_m);
          const int r = static_cast<int>(std::ceil(radius / res));
          const int z_lo = static_cast<int>(std::floor(std::min(p_tcp_hit.z(), p_hit.z()) / res)) - 1;
          const int z_hi = static_cast<int>(std::ceil(p_hit.z() / res));
          const int cx = static_cast<int>(std::lround(p_hit.x() / res)), cy = static_cast<int>(std::lround(p_hit.y() / res));
          for (int dx = -r; dx <= r; ++dx) {
            for (int dy = -r; dy <= r; ++dy) {
              if (std::hypot(dx * res, dy * res) > radius) continue;
              for (int z = z_lo; z <= z_hi; ++z) failure->contact_cells.push_back({cx + dx, cy + dy, z});
            }
          }
        }
        return CollisionError(failure->detail);
      };
      PathReport rep;
      int step = -1;  // waypoint step of a collision
      s = TimeAndCheckCached(si, &seg, plan, &rep, &step);
      if (s.ok()) continue;
      Status hit;
      if (s.code() != StatusCode::kCollision) {
        failure->kind = MotionFailure::Kind::kTiming;
        failure->index = si;
        failure->detail = "timing segment " + std::to_string(si) + ": " + s.message();
        hit = Status(s.code(), failure->detail);
      } else {
        hit = collision(rep, step, config_.check_timed_samples ? "the timed segment " : "segment ");
      }
      // A smoothed leg the arm cannot follow goes back to its lattice cells (that leg only; the
      // segments before it keep their check) before any repair or joint-space pass.
      const int a_hit = seg_begin[si] + std::max(step, 0);
      const int seg_end = si + 1 < static_cast<int>(seg_begin.size()) ? seg_begin[si + 1] : n_pts - 1;
      if (s.code() == StatusCode::kCollision ? revert(a_hit, a_hit + 1) : revert(seg_begin[si], seg_end)) {
        rebuild = true;
        break;
      }
      if (!joint_pass || joint_ == nullptr) return hit;
      // RRTConnect is randomised: a path whose timed spline still touches something is re-planned
      // (a new random tree), up to joint_fallback_tries times.
      const Vector6d q_from = seg.q.front();
      Vector6d q_to = seg.q.back();
      if (collision_->InCollision(q_to)) {
        Vector6d q_free;
        if (FreeGoalConfiguration(q_from, q_to, &q_free).ok()) {
          q_to = q_free;
          if (si + 1 < static_cast<int>(plan->segments.size()) && !plan->segments[si + 1].q.empty()) {
            plan->segments[si + 1].q.front() = q_free;  // checked and timed when its turn comes
          }
        }
      }
      const int phase = seg.phases.back();
      Status last = hit;
      for (int attempt = 0; attempt < std::max(1, config_.joint_fallback_tries); ++attempt) {
        std::vector<Vector6d> q_joint;
        const auto t_j = std::chrono::steady_clock::now();
        last = joint_->Plan(tcp_region_ != nullptr ? *tcp_region_ : free, q_from, q_to, &q_joint);
        plan->joint_ms += MsSince(t_j);
        if (!last.ok()) break;  // no path at all: another tree is unlikely to help within the budget
        seg.q = std::move(q_joint);
        seg.tcp_m.clear();
        seg.cells.clear();
        seg.phases.assign(seg.q.size(), phase);
        for (const Vector6d& q : seg.q) {
          Cell c;
          Eigen::Vector3d p;
          if (!(s = CellOfJoints(q, &c, &p)).ok()) return s;
          seg.tcp_m.push_back(p);
          seg.cells.push_back(c);
        }
        last = TimeAndCheck(&seg, plan, &rep, &step);
        if (last.ok()) break;
      }
      if (!last.ok()) {
        failure->detail += "; joint-space fallback: " + last.message();
        return Status(hit.code(), failure->detail);
      }
      *failure = MotionFailure();
      ++plan->joint_fallback_segments;
      plan->used_fallback = true;
    }
    if (rebuild) continue;
    if (plan->joint_fallback_segments > 0) {
      // The lattice path of record follows the executed TCP: the segments' cells in order, gaps
      // filled with unit steps (x, then y, then z), so it stays a chain of lattice neighbours.
      std::vector<Cell> cells{plan->start_cell};
      std::vector<int> phases{plan->lattice_phases.front()};
      for (const MotionSegment& seg : plan->segments) {
        for (std::size_t i = 0; i < seg.cells.size(); ++i) {
          const Cell& c = seg.cells[i];
          while (cells.back() != c) {
            Cell n = cells.back();
            int a = 0;
            while (n[a] == c[a]) ++a;
            n[a] += c[a] > n[a] ? 1 : -1;
            cells.push_back(n);
            phases.push_back(seg.phases[i]);
          }
        }
      }
      plan->lattice_path = std::move(cells);
      plan->lattice_phases = std::move(phases);
    }
    return Status::Ok();
  }
}

}  // namespace pathformer

