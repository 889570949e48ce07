// Lattice planning for the runtime: the model first, exact A* as the fallback.
//
// PlanLattice decodes with the policy; if the decoded path is not a success (valid, free, visits
// the waypoints in order and ends on the last one: it dead-ended, wandered until t_max or
// stopped early), it keeps the model's path up to the last waypoint it reached (what follows is
// wandering) and plans the remaining waypoints with A*, reporting used_fallback = true. The
// model's own output stays in `decode`, so model-only metrics never see a fallback plan.
#pragma once

#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/planning/astar.h"
#include "pathformer/planning/lattice_decoder.h"

namespace pathformer {

struct PlanResult {
  std::vector<Cell> path;      // the plan to execute, start excluded
  bool used_fallback = false;  // path contains an A* part
  bool model_success = false;  // the decoder's path alone succeeded
  int model_prefix_len = 0;    // cells of the model's path kept in `path`
  int waypoints_by_model = 0;  // waypoints the kept model prefix reaches
  DecodeResult decode;         // the decoder's own output (never contains fallback cells)
  double astar_ms = 0.0;
};

// Errors: invalid requests (as LatticeDecoder::Decode), policy failures, and NoSolution when
// neither the model nor A* reaches the waypoints.
Status PlanLattice(LatticeDecoder* decoder, AStarPlanner* astar, const DecodeRequest& request,
                   PlanResult* result);

}  // namespace pathformer
