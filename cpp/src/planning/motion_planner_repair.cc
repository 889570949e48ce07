// MotionPlanner's repairs: blocking the cells where the arm body collides, re-routing the stretch
// of the lattice path around them (the local repair), and a collision-free posture for the end of
// a segment the joint-space pass plans.
#include <algorithm>
#include <cmath>

#include "pathformer/planning/motion_planner.h"

namespace pathformer {

int MotionPlanner::BlockAround(const MotionFailure& failure, const std::vector<Cell>& keep, const Cell& start,
                               const std::vector<uint8_t>& free, std::vector<uint8_t>* work) const {
  if (work->size() != free.size()) *work = free;
  int blocked = 0;
  auto block = [&](const Cell& c, int r) {
    for (int dx = -r; dx <= r; ++dx) {
      for (int dy = -r; dy <= r; ++dy) {
        for (int dz = -r; dz <= r; ++dz) {
          const Cell n{c[0] + dx, c[1] + dy, c[2] + dz};
          if (!lattice_.in_bounds(n) || n == start || std::find(keep.begin(), keep.end(), n) != keep.end()) continue;
          uint8_t& f = (*work)[lattice_.flat(n)];
          if (f != 0) {
            f = 0;
            ++blocked;
          }
        }
      }
    }
  };
  for (const Cell& c : failure.cells) block(c, config_.repair_radius_cells);
  for (const Cell& c : failure.contact_cells) block(c, 0);
  return blocked;
}

Status MotionPlanner::SpliceAround(const std::vector<uint8_t>& mask, const TaskRequest& request,
                                   const std::vector<Cell>& path, int step, int width, std::vector<Cell>* out,
                                   int* first_changed) {
  const int n = static_cast<int>(path.size());
  if (step < 0 || step >= n || width < 0) return InvalidArgument("SpliceAround: step outside the path");
  auto is_free = [&](const Cell& c) { return lattice_.in_bounds(c) && mask[lattice_.flat(c)] != 0; };
  // The window's ends: `width` steps before and after the colliding step, moved outwards until
  // they are free (the start and the task waypoints are never blocked, so this ends).
  int lo = std::max(0, step - width);
  int hi = std::min(n - 1, step + 1 + width);
  while (lo > 0 && !is_free(path[lo])) --lo;
  while (hi < n - 1 && !is_free(path[hi])) ++hi;
  if (!is_free(path[lo]) || !is_free(path[hi])) return NoSolution("the path's ends are blocked");
  // The task waypoints the window passes, in order (their first visits along the path, as
  // Attempt assigns them).
  std::vector<Cell> targets;
  const int n_wp = static_cast<int>(request.waypoints.size());
  for (int i = 0, wp = 0; i < n && wp < n_wp; ++i) {
    while (wp < n_wp && path[i] == request.waypoints[wp].cell) {
      if (i > lo && i < hi) targets.push_back(path[i]);
      ++wp;
    }
  }
  targets.push_back(path[hi]);
  std::vector<Cell> mid;
  const Status s = astar_->PlanThrough(mask, path[lo], targets, &mid, filter_);
  if (!s.ok()) return s;
  out->assign(path.begin(), path.begin() + lo + 1);
  out->insert(out->end(), mid.begin(), mid.end());
  out->insert(out->end(), path.begin() + hi + 1, path.end());
  int k = 0;
  const int m = static_cast<int>(std::min(out->size(), path.size()));
  while (k < m && (*out)[k] == path[k]) ++k;
  *first_changed = k;
  return Status::Ok();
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

}  // namespace pathformer
