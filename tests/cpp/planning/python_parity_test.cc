// Cross-language parity on a generated corpus: the Python evaluator (onnxruntime through
// pathformer.decode) and the C++ decoder must decode the same paths with the tiny model (greedy;
// the pruned beam, speculative on the C++ side, with the turn penalty, select shortest and merge)
// and with the shipped model (its default value-guided, merged beam with rollouts and leg_best,
// without leg_best, with the head's value, and pruned (+ speculative, which the rollout beam does not use)).
// Needs PATHFORMER_PYTHON (the project venv); skipped without it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <unistd.h>

#include "pathformer/planning/eval_corpus.h"
#include "pathformer/planning/lattice_decoder.h"
#include "pathformer/planning/path_metrics.h"

namespace pathformer {
namespace {

// Decodes the first `limit` trajectories of a generated 60-trajectory corpus with Python
// (`pathformer eval` + extra flags) and with the C++ decoder `cfg`; expects >= 99.9 % identical
// paths and, when all are, equal metrics.
void ExpectParity(const std::string& py_decoder_flags, const LatticeDecoder::Config& cfg,
                  const char* what, int limit,
                  const std::string& model = std::string(PATHFORMER_TEST_DATA) + "/tiny_model.onnx") {
  const std::string py = PATHFORMER_PYTHON;
  char tmpl[] = "/tmp/pathformer_parity_XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string tmp = tmpl, corpus = tmp + "/corpus", out = tmp + "/eval";
  const std::string cd = std::string("cd ") + PATHFORMER_SOURCE_DIR + "/python_train && ";
  ASSERT_EQ(0, std::system((cd + py + " -m pathformer.cli corpus --n 60 --seed 5 --quiet --out " + corpus +
                            " > " + tmp + "/corpus.log 2>&1").c_str()))
      << "corpus generation failed, see " << tmp << "/corpus.log";
  ASSERT_EQ(0, std::system((cd + py + " -m pathformer.cli eval --model " + model + " --corpus " + corpus +
                            " --split all --limit " + std::to_string(limit) + " " + py_decoder_flags +
                            " --no-baselines --out " + out + " > " +
                            tmp + "/eval.log 2>&1").c_str()))
      << "python eval failed, see " << tmp << "/eval.log";

  EvalCorpus c;
  Status s = LoadEvalCorpus(corpus, "all", &c);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(c.trajectories.size(), 60u);
  std::unique_ptr<OnnxPolicy> policy;
  s = OnnxPolicy::LoadFromFile(model, {}, &policy);
  ASSERT_TRUE(s.ok()) << s.ToString();
  LatticeDecoder dec(policy.get(), cfg);  // t_max = the model's, as `pathformer eval`

  std::ifstream pred(out + "/predictions.jsonl");
  ASSERT_TRUE(pred);
  std::string line;
  int n = 0, same = 0, same_term = 0;
  std::vector<TrajectoryScore> scores;
  for (const CorpusTrajectory& t : c.trajectories) {
    if (n == limit) break;
    ASSERT_TRUE(std::getline(pred, line));
    const nlohmann::json p = nlohmann::json::parse(line);
    ASSERT_EQ(p["id"], t.id);
    std::vector<Cell> py_path;
    for (const auto& cell : p["pred"]) py_path.push_back({cell[0], cell[1], cell[2]});
    DecodeRequest req;
    req.free = &c.free[t.scene];
    req.start = t.start;
    for (const auto& w : t.waypoints) {
      req.waypoints.push_back(w.cell);
      req.phases.push_back(PhaseId(w.phase));
    }
    req.task = TaskId(t.task);
    DecodeResult r;
    s = dec.Decode(req, &r);
    ASSERT_TRUE(s.ok()) << s.ToString();
    ++n;
    same += r.path == py_path;
    same_term += r.terminated == p["terminated"].get<bool>();
    std::vector<Cell> wps = req.waypoints;
    scores.push_back(ScoreTrajectory(t.start, wps, r.path, t.path, req.free, c.lattice));
  }
  std::printf("C++ vs Python %s paths: %d / %d identical, terminated flag %d / %d\n", what, same, n,
              same_term, n);
  EXPECT_GE(same, static_cast<int>(std::ceil(0.999 * n)));
  // identical paths => identical metrics
  if (same == n) {
    std::ifstream mf(out + "/metrics.json");
    const nlohmann::json m = nlohmann::json::parse(mf);
    const nlohmann::json a = AggregateScores(scores);
    for (const char* k : {"stepwise_accuracy", "precision", "recall", "f1", "valid_rate",
                          "collision_free_rate", "success_rate"}) {
      EXPECT_NEAR(a[k].get<double>(), m["model"][k].get<double>(), 1e-12) << k;
    }
  }
  std::system(("rm -rf " + tmp).c_str());
}

bool HavePython() {
  const std::string py = PATHFORMER_PYTHON;
  return !py.empty() && access(py.c_str(), X_OK) == 0;
}

TEST(PythonParity, GreedyPathsOnGeneratedCorpus) {
  if (!HavePython()) GTEST_SKIP() << "PATHFORMER_PYTHON not set";
  LatticeDecoder::Config cfg;
  cfg.mode = LatticeDecoder::Mode::kGreedy;
  ExpectParity("--decoder greedy", cfg, "greedy", 60);
}

// The pruned beam (C++: speculative, 12 drafted moves per row) against Python's pruned beam
// (20 trajectories: the tiny model's beams are long and slow in Python).
TEST(PythonParity, PrunedBeamPathsOnGeneratedCorpus) {
  if (!HavePython()) GTEST_SKIP() << "PATHFORMER_PYTHON not set";
  LatticeDecoder::Config cfg;
  cfg.mode = LatticeDecoder::Mode::kBeam;
  cfg.beam_prune = 1.0;
  cfg.beam_speculative_draft = 12;
  ExpectParity("--decoder beam --beam 5 --prune 1.0", cfg, "pruned speculative beam-5", 20);
  // The turn penalty subtracts the same double from the same log-probabilities on both sides.
  cfg.turn_penalty = 1.0;
  ExpectParity("--decoder beam --beam 5 --prune 1.0 --turn-penalty 1.0", cfg,
               "pruned speculative beam-5 with a turn penalty", 20);
  // The shortest, fewest-turn finish: the same stop step and the same (length, turns, score) order.
  cfg.select = BeamSelect::kShortest;
  ExpectParity("--decoder beam --beam 5 --prune 1.0 --turn-penalty 1.0 --select shortest", cfg,
               "pruned speculative beam-5, select shortest", 20);
  // One hypothesis per state: the same duplicates found in the same candidate order, the same
  // dominant path kept (turns, then the move order), the same drafted rows followed.
  cfg.merge = true;
  ExpectParity("--decoder beam --beam 5 --prune 1.0 --turn-penalty 1.0 --select shortest --merge", cfg,
               "pruned speculative beam-5, select shortest, merged", 20);
  cfg.leg_stop = true;
  ExpectParity("--decoder beam --beam 5 --prune 1.0 --turn-penalty 1.0 --select shortest --merge --leg-stop", cfg,
               "pruned speculative beam-5, select shortest, merged, legs stopped", 20);
  // The closed set: the same first arrivals recorded in the same candidate order, the same
  // fallback when a step has only closed candidates.
  cfg.closed = true;
  ExpectParity("--decoder beam --beam 5 --prune 1.0 --turn-penalty 1.0 --select shortest --merge --leg-stop --closed",
               cfg, "pruned speculative beam-5, select shortest, merged, legs stopped, closed", 20);
}

// The shipped model's default beam (value-guided: its exported value_weight on both sides), one
// token per call and pruned at 4 nats with drafted rows (the runtime's fast beam).
TEST(PythonParity, ShippedModelValueGuidedBeamOnGeneratedCorpus) {
  if (!HavePython()) GTEST_SKIP() << "PATHFORMER_PYTHON not set";
  const std::string model = std::string(PATHFORMER_SOURCE_DIR) + "/models/pathformer.onnx";
  LatticeDecoder::Config cfg;
  cfg.mode = LatticeDecoder::Mode::kBeam;
  ExpectParity("--decoder beam --beam 5", cfg, "shipped value-guided beam-5 (rollouts, leg_best)", 60, model);
  cfg.leg_best = false;
  ExpectParity("--decoder beam --beam 5 --no-leg-best", cfg, "shipped value-guided beam-5, rollouts without leg_best",
               60, model);
  cfg.leg_best.reset();
  cfg.rollout = false;
  ExpectParity("--decoder beam --beam 5 --no-rollout", cfg, "shipped value-guided beam-5, the head's value", 60, model);
  cfg.rollout.reset();
  cfg.beam_prune = 4.0;
  cfg.beam_speculative_draft = 12;
  ExpectParity("--decoder beam --beam 5 --prune 4", cfg, "shipped pruned speculative value-guided beam-5",
               60, model);
}

}  // namespace
}  // namespace pathformer
