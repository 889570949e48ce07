#include "bench_selection.h"

#include "bench_stats.h"

namespace pathformer::bench {

Status SelectRequests(const Workload& w, int n_req, IkSolver* ik, double tcp_tolerance_m, const Vector6d& q_home,
                      CollisionChecker* checker, CollisionChecker* checker_unsliced, std::vector<Selected>* selected,
                      std::map<std::string, int>* skipped) {
  const LatticeSpec& L = w.corpus.lattice;
  auto centre = [&](const Cell& c) -> Eigen::Vector3d {
    return L.resolution_m * Eigen::Vector3d(c[0], c[1], c[2]);
  };
  Status s = Status::Ok();
  int scene = -1;
  for (int i = 0; i < static_cast<int>(w.corpus.trajectories.size()) && static_cast<int>(selected->size()) < n_req; ++i) {
    const CorpusTrajectory& t = w.corpus.trajectories[i];
    if (t.scene != scene) {
      if (!(s = checker->SetEnvironment(w.trees[t.scene], w.T_base_map)).ok()) return s;
      if (!(s = checker_unsliced->SetEnvironment(w.trees[t.scene], w.T_base_map)).ok()) return s;
      scene = t.scene;
    }
    Selected sel{i, Vector6d::Zero(), {}, 0.0};
    IkSolver::Report rep;
    s = ik->SolveToolDown(centre(t.start), q_home, &sel.q_start, &rep);
    if (!s.ok() || rep.pos_err_m > tcp_tolerance_m) {
      ++(*skipped)["start_no_ik"];
      continue;
    }
    if (checker->InCollision(sel.q_start)) {
      ++(*skipped)["start_arm_in_collision"];
      continue;
    }
    sel.q_chain.push_back(sel.q_start);
    const char* why = nullptr;
    Stopwatch sw;
    for (const Waypoint& wp : w.requests[i].waypoints) {
      Vector6d q;
      s = ik->SolveToolDown(centre(wp.cell), sel.q_chain.back(), &q, &rep);
      if (!s.ok() || rep.pos_err_m > tcp_tolerance_m) {
        why = "waypoint_no_ik";
        break;
      }
      if (checker->InCollision(q)) {
        why = "waypoint_arm_in_collision";
        break;
      }
      sel.q_chain.push_back(q);
    }
    sel.goal_ik_ms = sw.WallMs();
    if (why != nullptr) {
      ++(*skipped)[why];
      continue;
    }
    selected->push_back(std::move(sel));
  }
  return Status::Ok();
}

}  // namespace pathformer::bench
