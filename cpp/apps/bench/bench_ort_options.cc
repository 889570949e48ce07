#include "bench_ort_options.h"

#include <memory>
#include <vector>

namespace pathformer::bench {
namespace {

struct Variant {
  const char* name;
  int level;
  bool arena;
  bool pattern;
  bool compare;  // the --ort-compare-model graph
};

}  // namespace

Status OrtOptionsJson(const std::string& model_bytes, const std::string& compare_path, const OnnxPolicy::Config& base,
                      const Workload& w, int reps, Json* out) {
  std::vector<Variant> variants = {{"default_all_optimisations", 99, true, true, false},
                                   {"extended_optimisations", 2, true, true, false},
                                   {"basic_optimisations", 1, true, true, false},
                                   {"no_optimisations", 0, true, true, false},
                                   {"no_cpu_arena", 99, false, true, false},
                                   {"no_memory_pattern", 99, true, false, false}};
  if (!compare_path.empty()) variants.push_back({"compare_model", 99, true, true, true});
  std::vector<std::unique_ptr<OnnxPolicy>> policies(variants.size());
  for (std::size_t v = 0; v < variants.size(); ++v) {
    OnnxPolicy::Config c = base;
    c.graph_optimization_level = variants[v].level;
    c.cpu_mem_arena = variants[v].arena;
    c.mem_pattern = variants[v].pattern;
    c.max_batch = 10;
    c.max_tokens_per_step = 17;
    c.cache_scene_prefix = false;
    Status s = variants[v].compare ? OnnxPolicy::LoadFromFile(compare_path, c, &policies[v])
                                   : OnnxPolicy::LoadFromBytes(model_bytes.data(), model_bytes.size(), c, &policies[v]);
    if (!s.ok()) return Status(s.code(), std::string("ort option ") + variants[v].name + ": " + s.ToString());
  }
  const CorpusTrajectory& tr = w.corpus.trajectories.front();
  const std::vector<uint8_t>& free = w.corpus.free[tr.scene];
  // Three kinds of call: (rows, tokens) = (1, 1), (1, 17), (10, 1).
  const int shapes[3][2] = {{1, 1}, {1, 17}, {10, 1}};
  const char* shape_names[3] = {"call_ms_1_token", "call_ms_17_tokens", "call_ms_10_rows"};
  std::vector<std::vector<double>> ms(variants.size() * 3);
  std::vector<StepFeatures> feeds(170);
  std::vector<float> logits(170 * kNumLogits);
  Status s;
  for (int rep = 0; rep < reps; ++rep) {
    for (std::size_t v = 0; v < variants.size(); ++v) {
      OnnxPolicy* p = policies[v].get();
      for (int k = 0; k < 3; ++k) {
        const int rows = shapes[k][0], tokens = shapes[k][1];
        if (!(s = p->BeginEpisode(free.data(), free.size())).ok()) return s;
        // t = 0..9 one token per call (the prefix in the first), then the timed call at t = 10.
        for (int t = 0; t <= 10; ++t) {
          const int n = t < 10 ? 1 : tokens;
          for (int r = 0; r < rows; ++r) {
            for (int j = 0; j < n; ++j) {
              StepFeatures& f = feeds[r * n + j];
              f = StepFeatures();
              f.cell = tr.start;
              f.goal = tr.waypoints.back().cell;
              f.phase = 0;
              f.task = 0;
              f.final = true;
              f.prev_move = t + j == 0 ? kTerminal : 0;
              f.t = t + j;
            }
          }
          Stopwatch sw;
          if (!(s = p->StepTokens(feeds.data(), rows, n, logits.data())).ok()) return s;
          if (t == 10) ms[v * 3 + k].push_back(sw.WallMs());
        }
      }
    }
  }
  Json j;
  j["source"] = "OnnxPolicy::StepTokens at t = 10 after the scene prefix, variants alternated rep by rep";
  j["reps"] = reps;
  if (!compare_path.empty()) j["compare_model"] = compare_path;
  for (std::size_t v = 0; v < variants.size(); ++v) {
    Json e;
    e["graph_optimization_level"] = variants[v].level;
    e["cpu_mem_arena"] = variants[v].arena;
    e["mem_pattern"] = variants[v].pattern;
    for (int k = 0; k < 3; ++k) e[shape_names[k]] = Summary(ms[v * 3 + k]);
    j[variants[v].name] = e;
  }
  *out = j;
  return Status::Ok();
}

}  // namespace pathformer::bench
