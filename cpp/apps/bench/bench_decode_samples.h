// pathformer_bench: the samples of one decoder over the benchmark's requests (per trajectory and
// per step, by length class of the expert path) and their JSON summary.
#pragma once

#include <vector>

#include "bench_stats.h"
#include "pathformer/planning/lattice_decoder.h"

namespace pathformer::bench {

// Samples of one decoder, by length class.
struct DecodeSamples {
  std::vector<double> traj_ms[3], traj_cpu_ms[3], step_ms[3];  // [all, short, long]
  std::vector<double> overhead_us_per_step, step_t10_ms, step_t100_ms;
  std::vector<double> traj_ms_60;  // decoded paths of 50..70 moves (the "60-step path" target)
  std::vector<double> traj_cpu_ms_60;  // their thread CPU time
  int success = 0, n = 0, terminated = 0;
  long steps = 0, moves = 0;

  void Add(const DecodeResult& r, bool ok, bool is_short, double cpu_ms);
  Json ToJson() const;
};

}  // namespace pathformer::bench
