// MotionPlanner's any-angle smoothing (Config::smooth_path): the legs of an attempt's lattice
// path string-pulled by PathSmoother, and the Cartesian waypoints along them (motion_planner_
// attempt.cc solves, times and checks them, and sends a smoothed leg that fails back to its cells).
#include <algorithm>
#include <chrono>
#include <cmath>

#include "pathformer/common/stopwatch.h"
#include "pathformer/planning/motion_planner.h"

namespace pathformer {

void MotionPlanner::SmoothLegs(const std::vector<uint8_t>& free, const TaskRequest& request,
                               const std::vector<int>& reached_at, MotionPlan* plan, Legs* legs) {
  // Legs end on the task waypoints, so none is ever cut; with an exact target the last lattice
  // step is a leg of its own: it becomes the straight segment to the target, as without smoothing.
  const int n_cells = static_cast<int>(plan->lattice_path.size());
  legs->bounds.assign(1, 0);
  for (int r : reached_at) legs->bounds.push_back(r);
  if (request.exact_target_m && n_cells > 2) legs->bounds.push_back(n_cells - 2);
  legs->bounds.push_back(n_cells - 1);
  std::sort(legs->bounds.begin(), legs->bounds.end());
  legs->bounds.erase(std::unique(legs->bounds.begin(), legs->bounds.end()), legs->bounds.end());
  const int n_legs = std::max(static_cast<int>(legs->bounds.size()) - 1, 0);
  legs->corners.assign(n_legs, {});
  legs->smoothed.assign(n_legs, 0);
  legs->raw.assign(n_legs, 0);
  if (!config_.smooth_path) return;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n_legs; ++k) {
    const int lo = legs->bounds[k], hi = legs->bounds[k + 1];
    std::vector<int>& corners = legs->corners[k];
    // A leg the smoother refuses (it cannot be: the cells are the plan's own) stays on its cells.
    if (!smoother_.SmoothLeg(free, filter_, plan->lattice_path, lo, hi, &corners).ok()) corners.clear();
    legs->smoothed[k] = static_cast<uint8_t>(!corners.empty() && static_cast<int>(corners.size()) < hi - lo);
  }
  plan->smooth_ms += MsSince(t0);
}

void MotionPlanner::CartesianWaypoints(const MotionPlan& plan, const Eigen::Vector3d& p_tcp,
                                       const TaskRequest& request, const Legs& legs, CartesianPath* out,
                                       int* smoothed_legs) const {
  // A straight segment between corners a < b is followed in Cartesian space, every step_m at most
  // (each point its own IK, chained): the joint spline through them stays near the line whose
  // cells were tested. Its points count as path index a + ceil((b - a) s / m), increasing to b, so
  // the splits at the task waypoints stay where they were; cell_at is the cell each point is in.
  const std::vector<Cell>& path = plan.lattice_path;
  const int n_cells = static_cast<int>(path.size());
  const int n_legs = static_cast<int>(legs.corners.size());
  const double step_m = config_.smooth_step_m > 0.0 ? config_.smooth_step_m : lattice_.resolution_m;
  out->tcp.assign(1, p_tcp);
  out->cell_of.assign(1, 0);
  out->cell_at.assign(1, plan.start_cell);
  out->leg_of.assign(1, -1);
  auto resize = [&](int cell, const Cell& at, int leg) {
    out->cell_of.resize(out->tcp.size(), cell);
    out->cell_at.resize(out->tcp.size(), at);
    out->leg_of.resize(out->tcp.size(), leg);
  };
  if ((CellCentre(plan.start_cell) - p_tcp).norm() > config_.start_snap_m) {
    AppendLine(p_tcp, CellCentre(plan.start_cell), config_.exact_step_m, &out->tcp);
    resize(0, plan.start_cell, -1);
  }
  *smoothed_legs = 0;
  for (int k = 0; k < n_legs; ++k) {
    const bool smooth = legs.smoothed[k] && !legs.raw[k];
    *smoothed_legs += smooth ? 1 : 0;
    int a = legs.bounds[k];
    const int n_corners = smooth ? static_cast<int>(legs.corners[k].size()) : legs.bounds[k + 1] - legs.bounds[k];
    for (int c = 0; c < n_corners; ++c) {
      const int b = smooth ? legs.corners[k][c] : legs.bounds[k] + 1 + c;
      if (b == a + 1) {
        out->tcp.push_back(CellCentre(path[b]));
        resize(b, path[b], k);
      } else {
        const Eigen::Vector3d pa = CellCentre(path[a]), pb = CellCentre(path[b]);
        const int m = std::max(1, static_cast<int>(std::ceil((pb - pa).norm() / step_m - 1e-9)));
        for (int s = 1; s <= m; ++s) {
          const Eigen::Vector3d p = pa + (pb - pa) * (static_cast<double>(s) / m);
          Cell in = path[b];
          if (s < m) {
            for (int ax = 0; ax < 3; ++ax) in[ax] = static_cast<int>(std::lround(p[ax] / lattice_.resolution_m));
          }
          out->tcp.push_back(p);
          resize(a + ((b - a) * s + m - 1) / m, in, k);
        }
      }
      a = b;
    }
  }
  if (request.exact_target_m) {
    // The last lattice step becomes a straight segment to the millimetre target.
    const Eigen::Vector3d target = Eigen::Vector3d::Map(request.exact_target_m->data());
    if (n_cells > 1) {
      out->tcp.pop_back();
      out->cell_of.pop_back();
      out->cell_at.pop_back();
      out->leg_of.pop_back();
    }
    const Eigen::Vector3d from = out->tcp.back();
    if ((target - from).norm() > 1e-6) {
      AppendLine(from, target, config_.exact_step_m, &out->tcp);
      resize(n_cells - 1, path.back(), n_legs - 1);
    }
  }
}

}  // namespace pathformer
