// pathformer_bench's micro-benchmarks: the KV-cache step cost (OnnxPolicy::Step alone, one
// episode of fixed features: t = 0 prefix, t = 10, t = 100, a 60-step episode) and the depth-frame
// integration (OccupancyMap + lattice update at 640x480 and 1280x720).
#pragma once

#include <vector>

#include "bench_stats.h"
#include "bench_workload.h"
#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"
#include "pathformer/policy/onnx_policy.h"

namespace pathformer::bench {

// Per batch (0: one row, greedy; 1: `beam` rows): step times (ms) at t = 0, 10, 100 and the
// wall time of the first 60 steps, one sample per repetition.
struct KvTimings {
  int steps = 0;  // steps per episode: t = 0 .. steps - 1
  std::vector<double> t0[2], t10[2], t100[2], first60[2];
};

// reps episodes, trajectory indices[rep % size] each (its start, first waypoint, scene).
Status TimeKvCache(OnnxPolicy* policy, const Workload& w, const std::vector<int>& indices, int beam, int reps,
                   int max_steps, KvTimings* out);
// The JSON of decode.kv_cache.
Json KvCacheJson(const KvTimings& k, int reps);

// The JSON of "perception": frames depth frames of each size.
Status PerceptionJson(int frames, const LatticeSpec& L, Json* out);

}  // namespace pathformer::bench
