#include "pathformer/planning/motion_planner.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <limits>

namespace pathformer {
namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::string CellText(const Cell& c) {
  return "(" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) + ")";
}

}  // namespace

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
      timer_(timer), config_(config) {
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
  // The lattice mask knows the TCP's clearance only, not the arm's body: when the dense check
  // finds the arm hitting something, the cells of that step are blocked and the lattice path
  // re-planned around them (a local repair), up to max_collision_repairs times.
  std::vector<uint8_t> work;
  const std::vector<uint8_t>* mask = &free;
  MotionPlan totals;
  std::vector<Cell> keep;  // never blocked: the task waypoints
  for (const Waypoint& w : request.waypoints) keep.push_back(w.cell);
  LatticeDecoder* const decoder = decoder_;
  Status first_collision;
  MotionFailure first_failure;
  const bool can_fall_back = joint_ != nullptr && config_.joint_fallback;
  bool joint_pass = false;
  // Last resort: the model's path on the full mask, failing segments planned in joint space.
  auto start_joint_pass = [&] {
    joint_pass = true;
    mask = &free;
    decoder_ = decoder;
  };
  for (int attempt = 0;; ++attempt) {
    Status s = Attempt(*mask, q_current, request, joint_pass, plan, failure);
    if (!s.ok() && failure->kind == MotionFailure::Kind::kCollision && first_collision.ok()) {
      first_collision = s;
      first_failure = *failure;
    }
    // Repairs that end without a path report the collision that started them.
    if (!s.ok() && failure->kind != MotionFailure::Kind::kCollision && !first_collision.ok()) {
      s = first_collision;
      *failure = first_failure;
    }
    // A model that did not make it on the full mask is not asked again on the repaired one.
    if (attempt == 0 && !plan->model_success) decoder_ = nullptr;
    if (s.ok() || failure->kind != MotionFailure::Kind::kCollision || attempt >= config_.max_collision_repairs) {
      decoder_ = decoder;
    }
    totals.decode_ms += plan->decode_ms;
    totals.astar_ms += plan->astar_ms;
    totals.ik_ms += plan->ik_ms;
    totals.collision_ms += plan->collision_ms;
    totals.timing_ms += plan->timing_ms;
    totals.configurations_checked += plan->configurations_checked;
    totals.joint_ms += plan->joint_ms;
    totals.used_retry = totals.used_retry || plan->used_retry;  // in any attempt, not only the last
    totals.detour_retry = totals.detour_retry || plan->detour_retry;
    totals.detour_retry_kept = totals.detour_retry_kept || plan->detour_retry_kept;
    plan->decode_ms = totals.decode_ms;
    plan->astar_ms = totals.astar_ms;
    plan->ik_ms = totals.ik_ms;
    plan->collision_ms = totals.collision_ms;
    plan->timing_ms = totals.timing_ms;
    plan->configurations_checked = totals.configurations_checked;
    plan->joint_ms = totals.joint_ms;
    plan->used_retry = totals.used_retry;
    plan->detour_retry = totals.detour_retry;
    plan->detour_retry_kept = totals.detour_retry_kept;
    plan->collision_repairs = attempt;
    const bool collided = !s.ok() && failure->kind == MotionFailure::Kind::kCollision;
    const bool timing = !s.ok() && failure->kind == MotionFailure::Kind::kTiming;
    if ((collided || timing) && joint_pass) return s;  // the joint-space pass failed too
    if (((collided && attempt >= config_.max_collision_repairs) || timing) && can_fall_back) {
      start_joint_pass();
      continue;
    }
    if (s.ok() || !collided || attempt >= config_.max_collision_repairs) return s;
    int blocked = 0;
    std::vector<Cell> around;  // the step's cells and their lateral neighbours
    for (const Cell& c : failure->cells) {
      for (int dx = -config_.repair_radius_cells; dx <= config_.repair_radius_cells; ++dx) {
        for (int dy = -config_.repair_radius_cells; dy <= config_.repair_radius_cells; ++dy) {
          for (int dz = -config_.repair_radius_cells; dz <= config_.repair_radius_cells; ++dz) {
            around.push_back({c[0] + dx, c[1] + dy, c[2] + dz});
          }
        }
      }
    }
    for (const Cell& c : around) {
      if (!lattice_.in_bounds(c)) continue;
      if (c == plan->start_cell || std::find(keep.begin(), keep.end(), c) != keep.end()) continue;
      if (mask != &work) {
        work = free;
        mask = &work;
      }
      if (work[lattice_.flat(c)] != 0) {
        work[lattice_.flat(c)] = 0;
        ++blocked;
      }
    }
    if (blocked == 0) {  // the collision is at a waypoint itself: nothing to route around
      decoder_ = decoder;
      if (!can_fall_back) return s;
      start_joint_pass();
    }
  }
}

Status MotionPlanner::FreeGoalConfiguration(const Vector6d& q_from, const Vector6d& q_goal,
                                            Vector6d* q_out) {
  Eigen::Isometry3d T;
  Status s = ik_->model().Forward(q_goal, &T);
  if (!s.ok()) return s;
  const Vector6d lo = ik_->model().lower_rad(), hi = ik_->model().upper_rad();
  uint64_t state = 0x9E3779B97F4A7C15ull;  // fixed: the search is a pure function of its inputs
  auto uniform = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0);
  };
  bool found = false;
  double best = 0.0;
  for (int k = 0; k <= config_.joint_fallback_goal_seeds; ++k) {
    Vector6d seed = q_from;
    if (k > 0) {
      for (int i = 0; i < RobotModel::kDof; ++i) {
        const double a = std::max(lo[i], -M_PI), b = std::min(hi[i], M_PI);
        seed[i] = a + (b - a) * uniform();
      }
    }
    Vector6d sol;
    IkSolver::Report rep;
    if (!ik_->SolveToolDown(T.translation(), seed, &sol, &rep).ok() ||
        rep.pos_err_m > config_.tcp_tolerance_m || collision_->InCollision(sol)) {
      continue;
    }
    const double d = (sol - q_from).norm();
    if (!found || d < best) {
      found = true;
      best = d;
      *q_out = sol;
    }
  }
  return found ? Status::Ok() : NoSolution("no collision-free tool-down configuration at the segment's end");
}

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

Status MotionPlanner::Attempt(const std::vector<uint8_t>& free, const Vector6d& q_current,
                              const TaskRequest& request, bool joint_pass, MotionPlan* plan,
                              MotionFailure* failure) {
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

  // 2. Lattice path: the model, A* for what it does not reach.
  DecodeRequest dreq;
  dreq.free = &free;
  dreq.start = plan->start_cell;
  for (const Waypoint& w : request.waypoints) {
    if (free[lattice_.flat(w.cell)] == 0) {
      failure->kind = MotionFailure::Kind::kUnreachableGoal;
      failure->detail = "waypoint " + CellText(w.cell) + " is not a free workspace cell";
      return NoSolution(failure->detail);
    }
    dreq.waypoints.push_back(w.cell);
    dreq.phases.push_back(w.phase);
  }
  dreq.task = request.task_id;
  std::vector<Cell> path;
  if (decoder_ != nullptr) {
    PlanResult pr;
    s = PlanLattice(decoder_, astar_, dreq, &pr, retry_, config_.lattice);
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
    s = astar_->PlanThrough(free, dreq.start, dreq.waypoints, &path);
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

  // 4. Cartesian waypoints with the cell index they belong to.
  std::vector<Eigen::Vector3d> tcp{p_tcp};
  std::vector<int> cell_of{0};
  if ((CellCentre(plan->start_cell) - p_tcp).norm() > config_.start_snap_m) {
    AppendLine(p_tcp, CellCentre(plan->start_cell), config_.exact_step_m, &tcp);
    cell_of.resize(tcp.size(), 0);
  }
  const int n_cells = static_cast<int>(plan->lattice_path.size());
  for (int i = 1; i < n_cells; ++i) {
    tcp.push_back(CellCentre(plan->lattice_path[i]));
    cell_of.push_back(i);
  }
  if (request.exact_target_m) {
    // The last lattice step becomes a straight segment to the millimetre target.
    const Eigen::Vector3d target = Eigen::Vector3d::Map(request.exact_target_m->data());
    if (n_cells > 1) {
      tcp.pop_back();
      cell_of.pop_back();
    }
    const Eigen::Vector3d from = tcp.back();
    if ((target - from).norm() > 1e-6) {
      AppendLine(from, target, config_.exact_step_m, &tcp);
      cell_of.resize(tcp.size(), n_cells - 1);
    }
  }

  // 5. Joint waypoints: q_current itself, then IK seeded by the previous solution.
  auto t_ik = std::chrono::steady_clock::now();
  std::vector<Vector6d> q{q_current};
  const std::vector<Eigen::Vector3d> to_solve(tcp.begin() + 1, tcp.end());
  s = SolveChain(to_solve, q_current, 1, &q, &plan->max_tcp_error_m, failure);
  plan->ik_ms = MsSince(t_ik);
  if (!s.ok()) return s;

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
      seg.cells.push_back(plan->lattice_path[cell_of[i]]);
      seg.phases.push_back(plan->lattice_phases[cell_of[i]]);
    }
    seg.action = request.waypoints[k].action;
    seg.task_waypoint = k;
    plan->segments.push_back(std::move(seg));
    begin = end;
  }

  // 7. Timing and the dense joint-space collision check, per segment. In the joint-space pass a
  // segment that collides is re-planned by joint_ between its own end configurations.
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
      return CollisionError(failure->detail);
    };
    PathReport rep;
    int step = -1;  // waypoint step of a collision
    s = TimeAndCheck(&seg, plan, &rep, &step);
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

}  // namespace pathformer
