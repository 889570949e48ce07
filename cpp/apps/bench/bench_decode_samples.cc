#include "bench_decode_samples.h"

namespace pathformer::bench {

void DecodeSamples::Add(const DecodeResult& r, bool ok, bool is_short, double cpu_ms) {
  const int len = static_cast<int>(r.path.size());
  if (len >= 50 && len <= 70) {
    traj_ms_60.push_back(r.wall_ms);
    traj_cpu_ms_60.push_back(cpu_ms);
  }
  moves += len;
  for (int c : {0, is_short ? 1 : 2}) {
    traj_ms[c].push_back(r.wall_ms);
    traj_cpu_ms[c].push_back(cpu_ms);
    step_ms[c].insert(step_ms[c].end(), r.step_ms.begin(), r.step_ms.end());
  }
  if (r.steps > 0) overhead_us_per_step.push_back(1e3 * (r.wall_ms - r.policy_ms) / r.steps);
  if (r.step_ms.size() > 10) step_t10_ms.push_back(r.step_ms[10]);
  if (r.step_ms.size() > 100) step_t100_ms.push_back(r.step_ms[100]);
  success += ok ? 1 : 0;
  terminated += r.terminated ? 1 : 0;
  steps += r.steps;
  ++n;
}

Json DecodeSamples::ToJson() const {
  Json j;
  j["success_rate"] = Rate(success, n);
  j["terminated_rate"] = Rate(terminated, n);
  j["steps_mean"] = Round(n > 0 ? static_cast<double>(steps) / n : 0.0);
  j["moves_mean"] = Round(n > 0 ? static_cast<double>(moves) / n : 0.0);
  j["trajectory_ms_50_to_70_moves"] = Summary(traj_ms_60);
  j["trajectory_cpu_ms_50_to_70_moves"] = Summary(traj_cpu_ms_60);
  const char* names[3] = {"all", "short", "long"};
  for (int c = 0; c < 3; ++c) {
    j["trajectory_ms"][names[c]] = Summary(traj_ms[c]);
  }
  j["trajectory_cpu_ms"]["all"] = Summary(traj_cpu_ms[0]);
  for (int c = 0; c < 3; ++c) j["step_ms"][names[c]] = Summary(step_ms[c]);
  j["step_ms_at_t10"] = Summary(step_t10_ms);
  j["step_ms_at_t100"] = Summary(step_t100_ms);
  j["decoder_overhead_us_per_step"] = Summary(overhead_us_per_step);
  return j;
}

}  // namespace pathformer::bench
