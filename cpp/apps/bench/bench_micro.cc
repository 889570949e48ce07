#include "bench_micro.h"

#include <algorithm>
#include <string>
#include <utility>

#include "pathformer/perception/integration_benchmark.h"
#include "pathformer/perception/occupancy_map.h"

namespace pathformer::bench {

Status TimeKvCache(OnnxPolicy* policy, const Workload& w, const std::vector<int>& indices, int beam, int reps,
                   int max_steps, KvTimings* out) {
  const int steps = std::min(max_steps, policy->max_steps());
  out->steps = steps;
  Status s = Status::Ok();
  std::vector<StepFeatures> rows(beam);
  std::vector<float> logits(static_cast<std::size_t>(beam) * kNumLogits);
  for (int rep_i = 0; rep_i < reps; ++rep_i) {
    const int i = indices[rep_i % indices.size()];
    const CorpusTrajectory& t = w.corpus.trajectories[i];
    const LatticeRequest lr = ToLatticeRequest(w, i);
    for (int bi = 0; bi < 2; ++bi) {
      const int batch = bi == 0 ? 1 : beam;
      Stopwatch ep;
      const std::vector<uint8_t>& free = w.corpus.free[t.scene];
      if (!(s = policy->BeginEpisode(free.data(), free.size())).ok()) return s;
      for (int step = 0; step < steps; ++step) {
        for (int r = 0; r < batch; ++r) {
          StepFeatures& f = rows[r];
          f.cell = lr.start;
          f.goal = lr.waypoints.front();
          f.phase = lr.phases.front();
          f.task = lr.task;
          f.final = lr.waypoints.size() == 1;
          f.prev_move = step == 0 ? kTerminal : 0;
          f.t = step;
        }
        Stopwatch st;
        if (!(s = policy->Step(rows.data(), batch, logits.data())).ok()) return s;
        const double ms = st.WallMs();
        if (step == 0) out->t0[bi].push_back(ms);
        if (step == 10) out->t10[bi].push_back(ms);
        if (step == 100) out->t100[bi].push_back(ms);
        if (step == 59) out->first60[bi].push_back(ep.WallMs());
      }
    }
  }
  return Status::Ok();
}

Json KvCacheJson(const KvTimings& k, int reps) {
  Json kv;
  kv["source"] = "OnnxPolicy::Step alone, one episode of t = 0..100, fixed features";
  kv["reps"] = reps;
  kv["steps"] = k.steps;
  kv["greedy_60_step_decode_ms_p50"] = Summary(k.first60[0]).value("p50", 0.0);
  kv["greedy_60_step_decode_ms"] = Summary(k.first60[0]);
  const char* kv_names[2] = {"batch1", "batch5"};  // batch5: decode.beam_width rows
  for (int bi = 0; bi < 2; ++bi) {
    Json b;
    b["step_ms_t0_prefix"] = Summary(k.t0[bi]);
    b["step_ms_t10"] = Summary(k.t10[bi]);
    b["step_ms_t100"] = Summary(k.t100[bi]);
    b["t100_over_t10_p50"] = Ratio(Percentile(k.t100[bi], 50.0), Percentile(k.t10[bi], 50.0));
    kv[kv_names[bi]] = b;
  }
  kv["beam5_60_step_decode_ms"] = Summary(k.first60[1]);
  return kv;
}

Status PerceptionJson(int frames, const LatticeSpec& L, Json* out) {
  for (const auto& [wd, ht] : {std::pair<int, int>{640, 480}, std::pair<int, int>{1280, 720}}) {
    IntegrationTiming it;
    Status s = BenchmarkIntegration(wd, ht, frames, OccupancyMap::Config(), L, &it);
    if (!s.ok()) {
      return Status(s.code(), "depth integration " + std::to_string(wd) + "x" + std::to_string(ht) + ": " + s.ToString());
    }
    Json j;
    j["frames"] = it.frames;
    j["integrate_mean_ms"] = Round(it.integrate_mean_ms);
    j["integrate_max_ms"] = Round(it.integrate_max_ms);
    j["integrate_cpu_mean_ms"] = Round(it.integrate_cpu_mean_ms);
    j["lattice_update_mean_ms"] = Round(it.lattice_mean_ms);
    j["lattice_update_cpu_mean_ms"] = Round(it.lattice_cpu_mean_ms);
    j["total_mean_ms"] = Round(it.integrate_mean_ms + it.lattice_mean_ms);
    // Frame 0 builds the tree from nothing; the rest are the steady state of a running camera.
    j["first_frame_total_ms"] = Round(it.total_ms.front());
    if (it.total_ms.size() > 1) {
      const std::vector<double> steady(it.total_ms.begin() + 1, it.total_ms.end());
      const std::vector<double> steady_int(it.integrate_ms.begin() + 1, it.integrate_ms.end());
      j["steady"] = {{"frames", static_cast<int>(steady.size())},
                     {"total_ms", Summary(steady)},
                     {"integrate_ms", Summary(steady_int)}};
    }
    (*out)[std::to_string(wd) + "x" + std::to_string(ht)] = j;
  }
  return Status::Ok();
}

}  // namespace pathformer::bench
