// pathformer_bench: the peers on the same requests. Peer 1: exact A* on the lattice through the
// waypoints (the decoders' lengths against it). Peer 2: OMPL RRTConnect in joint space between
// the IK solutions of the start and of each waypoint (the full plan's time against it, on all
// requests and on those both solved). The report's "peers" section.
#pragma once

#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "bench_decoders.h"
#include "bench_full_plan.h"
#include "bench_quality.h"
#include "bench_runtime.h"
#include "bench_selection.h"

namespace pathformer::bench {

// The runtime planner's outcome on one request, for the side-by-side measures.
struct OursOutcome {
  bool planned = false;
  double plan_ms = 0.0;
  const MotionPlan* plan = nullptr;  // the plan (segments valid when planned)
  int expert_steps = 0;              // length of the corpus's expert path
  int clutter_cells = 0;             // occupied lattice cells of the scene
  // The same request planned without the any-angle smoothing and with its shortest-chain
  // method (null: that plan failed).
  const MotionPlan* unsmoothed = nullptr;
  const MotionPlan* shortest = nullptr;
};

class PeerComparison {
 public:
  // A* through d's waypoints; g / b: the one-token greedy and exact beam decodes of d.
  void MeasureAStar(BenchRuntime& rt, const DecodeRequest& d, const DecodeResult& g, bool g_ok, const DecodeResult& b,
                    bool b_ok);
  // OMPL between sel's IK solutions (RRTConnect, then OMPL's simplifier, timed apart); ours: the
  // runtime planner on the same request. plan_log (optional): one JSON line per request.
  Status MeasureOmpl(BenchRuntime& rt, const Selected& sel, const std::string& id, const OursOutcome& ours,
                     std::FILE* plan_log = nullptr);
  Json ToJson(const BenchRuntime& rt, const Args& args, const DecoderComparison& dec, const FullPlanMeasurement& fp,
              int n_bench) const;

 private:
  std::vector<double> astar_ms_, astar_len_ratio_greedy_, astar_len_ratio_beam_;
  int astar_ok_ = 0;
  std::vector<double> ompl_ms_, ompl_cpu_ms_, ompl_ok_ms_, goal_ik_ms_;
  int ompl_ok_ = 0, ompl_segments_ = 0;
  std::map<std::string, int> ompl_failures_;
  std::vector<double> paired_ours_ms_, paired_ompl_ms_;  // requests both solved
  // OMPL's breakdown over its successes: RRTConnect, the collision checks inside it, the
  // simplifier, and the runtime's timer on the simplified path.
  std::vector<double> ompl_solve_ms_, ompl_collision_ms_, ompl_simplify_ms_, ompl_timing_ms_, ompl_states_;
  std::vector<double> ompl_simplified_ms_;  // RRTConnect + simplifier, per request
  int ompl_timing_failures_ = 0;
  QualityComparison quality_;
  QualityComparison quality_unsmoothed_, quality_shortest_;  // the smoothing variants, same requests
  // Cost growth: per request, the expert path length, the scene's clutter, and both times.
  struct Growth {
    int steps, clutter;
    bool ours_ok, ompl_ok;
    double ours_ms, ompl_ms;
  };
  std::vector<Growth> growth_;
  Json GrowthJson() const;
};

}  // namespace pathformer::bench
