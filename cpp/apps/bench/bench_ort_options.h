// pathformer_bench's ONNX Runtime options: the policy call of the same graph (or another graph of
// the same model, e.g. int8) under each session option, one core, side by side: every variant
// loaded once, then the calls alternated variant by variant, rep by rep.
#pragma once

#include <string>

#include "bench_stats.h"
#include "bench_workload.h"
#include "pathformer/common/status.h"
#include "pathformer/policy/onnx_policy.h"

namespace pathformer::bench {

// decode.ort_options: per variant, p50 / p99 ms of a one-token call (batch 1, t = 10), a 17-token
// call (batch 1, t = 10: a speculative block) and a one-token call of 10 rows (t = 10: the rollout
// beam's shared rollout rows), each after the scene prefix; `model_bytes` is the graph the runtime
// runs, `compare_path` (may be empty) another graph timed with the default options.
Status OrtOptionsJson(const std::string& model_bytes, const std::string& compare_path, const OnnxPolicy::Config& base,
                      const Workload& w, int reps, Json* out);

}  // namespace pathformer::bench
