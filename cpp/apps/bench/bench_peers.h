// pathformer_bench: the peers on the same requests. Peer 1: exact A* on the lattice through the
// waypoints (the decoders' lengths against it). Peer 2: OMPL RRTConnect in joint space between
// the IK solutions of the start and of each waypoint (the full plan's time against it, on all
// requests and on those both solved). The report's "peers" section.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "bench_decoders.h"
#include "bench_full_plan.h"
#include "bench_runtime.h"
#include "bench_selection.h"

namespace pathformer::bench {

class PeerComparison {
 public:
  // A* through d's waypoints; g / b: the one-token greedy and exact beam decodes of d.
  void MeasureAStar(BenchRuntime& rt, const DecodeRequest& d, const DecodeResult& g, bool g_ok, const DecodeResult& b,
                    bool b_ok);
  // OMPL between sel's IK solutions; planned / plan_ms: the runtime planner on the same request.
  Status MeasureOmpl(BenchRuntime& rt, const Selected& sel, const std::string& id, bool planned, double plan_ms);
  Json ToJson(const BenchRuntime& rt, const Args& args, const DecoderComparison& dec, const FullPlanMeasurement& fp,
              int n_bench) const;

 private:
  std::vector<double> astar_ms_, astar_len_ratio_greedy_, astar_len_ratio_beam_;
  int astar_ok_ = 0;
  std::vector<double> ompl_ms_, ompl_cpu_ms_, ompl_ok_ms_, goal_ik_ms_;
  int ompl_ok_ = 0, ompl_segments_ = 0;
  std::map<std::string, int> ompl_failures_;
  std::vector<double> paired_ours_ms_, paired_ompl_ms_;  // requests both solved
};

}  // namespace pathformer::bench
