// pathformer_bench: which corpus requests are benchmarked. The corpus's free cells know the TCP's
// clearance only, so a start or waypoint can put the arm's body into a tall object; no planner
// can solve such a request (OMPL reports an invalid start/goal), and counting it would measure the
// corpus, not the planners. A request is benchmarked when the IK solutions of its start (from
// home) and of its waypoints (chained) are collision free; the others are skipped and counted.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "bench_workload.h"
#include "pathformer/collision/collision_checker.h"
#include "pathformer/kinematics/ik_solver.h"

namespace pathformer::bench {

struct Selected {
  int index;
  Vector6d q_start;
  std::vector<Vector6d> q_chain;  // start, then one per waypoint (OMPL's queries)
  double goal_ik_ms;
};

// The first n_req arm-feasible requests of w, in corpus order; the others considered on the way,
// by reason, into *skipped. Sets both checkers' environment to each scene it visits.
Status SelectRequests(const Workload& w, int n_req, IkSolver* ik, double tcp_tolerance_m, const Vector6d& q_home,
                      CollisionChecker* checker, CollisionChecker* checker_unsliced, std::vector<Selected>* selected,
                      std::map<std::string, int>* skipped);

}  // namespace pathformer::bench
