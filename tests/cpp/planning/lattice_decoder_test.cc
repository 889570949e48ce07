#include "pathformer/planning/lattice_decoder.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "../policy/golden_tiny.h"
#include "shipped_open_reach.h"

namespace pathformer {
namespace {

using testing::GoldenTiny;

class LatticeDecoderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    golden_ = new GoldenTiny();
    ASSERT_TRUE(testing::LoadGoldenTiny(golden_));
    Status s = OnnxPolicy::LoadFromFile(testing::TinyModelPath(), {}, &policy_);
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  static void TearDownTestSuite() {
    policy_.reset();
    delete golden_;
  }
  static LatticeDecoder::Config Cfg(LatticeDecoder::Mode mode) {
    LatticeDecoder::Config c;
    c.mode = mode;
    c.t_max = golden_->t_max;
    c.beam = golden_->beam;
    c.speculative_draft = 0;  // one token per call unless a test asks for speculation
    return c;
  }
  static GoldenTiny* golden_;
  static std::unique_ptr<OnnxPolicy> policy_;
};
GoldenTiny* LatticeDecoderTest::golden_ = nullptr;
std::unique_ptr<OnnxPolicy> LatticeDecoderTest::policy_;

std::string Str(const std::vector<Cell>& p) {
  std::string s;
  for (const Cell& c : p) s += "(" + std::to_string(c[0]) + "," + std::to_string(c[1]) + "," + std::to_string(c[2]) + ")";
  return s;
}

TEST_F(LatticeDecoderTest, GreedyMatchesGolden) {
  LatticeDecoder dec(policy_.get(), Cfg(LatticeDecoder::Mode::kGreedy));
  for (std::size_t i = 0; i < golden_->cases.size(); ++i) {
    const auto& gc = golden_->cases[i];
    DecodeResult r;
    Status s = dec.Decode(gc.request, &r);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(r.path, gc.greedy_path) << "case " << i << "\n got " << Str(r.path) << "\nwant " << Str(gc.greedy_path);
    EXPECT_EQ(r.terminated, gc.greedy_terminated) << "case " << i;
    EXPECT_EQ(r.steps, r.terminated ? static_cast<int>(r.path.size()) + 1 : static_cast<int>(r.path.size()));
  }
}

TEST_F(LatticeDecoderTest, BeamMatchesGolden) {
  LatticeDecoder dec(policy_.get(), Cfg(LatticeDecoder::Mode::kBeam));
  EXPECT_EQ(dec.beam(), 5);
  for (std::size_t i = 0; i < golden_->cases.size(); ++i) {
    const auto& gc = golden_->cases[i];
    DecodeResult r;
    Status s = dec.Decode(gc.request, &r);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(r.path, gc.beam_path) << "case " << i << "\n got " << Str(r.path) << "\nwant " << Str(gc.beam_path);
    EXPECT_EQ(r.terminated, gc.beam_terminated) << "case " << i;
  }
}

// The decoder is reusable: a second pass over the same requests gives the same paths.
TEST_F(LatticeDecoderTest, RepeatedDecodesAgree) {
  LatticeDecoder dec(policy_.get(), Cfg(LatticeDecoder::Mode::kBeam));
  DecodeResult a, b;
  ASSERT_TRUE(dec.Decode(golden_->cases[2].request, &a).ok());
  ASSERT_TRUE(dec.Decode(golden_->cases[0].request, &b).ok());
  ASSERT_TRUE(dec.Decode(golden_->cases[2].request, &b).ok());
  EXPECT_EQ(a.path, b.path);
}

// Every masked step is legal: adjacent, inside the lattice, on a free cell.
TEST_F(LatticeDecoderTest, MaskedPathsAreLegal) {
  const LatticeSpec L = policy_->info().lattice;
  for (auto mode : {LatticeDecoder::Mode::kGreedy, LatticeDecoder::Mode::kBeam}) {
    LatticeDecoder dec(policy_.get(), Cfg(mode));
    for (const auto& gc : golden_->cases) {
      DecodeResult r;
      ASSERT_TRUE(dec.Decode(gc.request, &r).ok());
      Cell prev = gc.request.start;
      for (const Cell& c : r.path) {
        ASSERT_TRUE(L.in_bounds(c));
        ASSERT_TRUE(golden_->free[L.flat(c)]);
        ASSERT_EQ(std::abs(c[0] - prev[0]) + std::abs(c[1] - prev[1]) + std::abs(c[2] - prev[2]), 1);
        prev = c;
      }
    }
  }
}

// Decodes every golden case with `spec` and `plain` (one token per call, both on `policy`):
// spec's path and flag are the golden ones (greedy's or the beam's), in no more policy calls, and
// greedy leaves only true tokens in the cache.
void ExpectGoldenPaths(const GoldenTiny& golden, const OnnxPolicy& policy, LatticeDecoder* plain,
                       LatticeDecoder* spec, bool beam, const std::string& what) {
  for (std::size_t i = 0; i < golden.cases.size(); ++i) {
    const auto& gc = golden.cases[i];
    DecodeResult a, b;
    ASSERT_TRUE(plain->Decode(gc.request, &a).ok());
    Status s = spec->Decode(gc.request, &b);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(b.path, beam ? gc.beam_path : gc.greedy_path) << what << " case " << i << "\n got " << Str(b.path);
    EXPECT_EQ(b.terminated, beam ? gc.beam_terminated : gc.greedy_terminated) << what << " case " << i;
    EXPECT_LE(b.steps, a.steps) << what << " case " << i;
    if (!beam) {
      EXPECT_EQ(policy.cache_len(), policy.info().n_prefix + a.steps) << "cache holds only true tokens";
    }
  }
}

// Speculative greedy keeps exactly the masked argmax of every state: same paths and terminal
// flags as one-token greedy (the golden files), in no more policy calls.
TEST_F(LatticeDecoderTest, SpeculativeGreedyEqualsGreedy) {
  LatticeDecoder plain(policy_.get(), Cfg(LatticeDecoder::Mode::kGreedy));
  using Source = LatticeDecoder::Config::DraftSource;
  for (const auto& [draft, source] : {std::pair{1, Source::kStraight}, {4, Source::kStraight},
                                      {15, Source::kStraight}, {1, Source::kManhattan},
                                      {4, Source::kManhattan}, {15, Source::kManhattan}}) {
    LatticeDecoder::Config c = Cfg(LatticeDecoder::Mode::kGreedy);
    c.speculative_draft = draft;
    c.draft_source = source;
    LatticeDecoder spec(policy_.get(), c);
    ExpectGoldenPaths(*golden_, *policy_, &plain, &spec, /*beam=*/false, "draft " + std::to_string(draft));
  }
}

// Speculative beam advances through each row's drafted tokens while every selected hypothesis
// is a drafted continuation: the same hypotheses as one token per call (the golden beam paths),
// in no more policy calls, with a cache of true tokens only; with the full draft every call or
// beam_adaptive_draft's shorter ones alike.
TEST_F(LatticeDecoderTest, SpeculativeBeamEqualsBeam) {
  LatticeDecoder plain(policy_.get(), Cfg(LatticeDecoder::Mode::kBeam));
  for (int draft : {1, 4, 15}) {
    for (bool adaptive : {false, true}) {
      LatticeDecoder::Config c = Cfg(LatticeDecoder::Mode::kBeam);
      c.beam_speculative_draft = draft;
      c.beam_adaptive_draft = adaptive;
      LatticeDecoder spec(policy_.get(), c);
      ExpectGoldenPaths(*golden_, *policy_, &plain, &spec, /*beam=*/true,
                        "draft " + std::to_string(draft) + (adaptive ? " adaptive" : " full"));
    }
  }
}

// Relative-threshold pruning: a threshold no hypothesis falls below is the exact beam; a tight
// one still decodes legal paths, and speculation does not change what it decodes.
TEST_F(LatticeDecoderTest, PrunedBeam) {
  LatticeDecoder::Config c = Cfg(LatticeDecoder::Mode::kBeam);
  c.beam_prune = 1e9;
  LatticeDecoder loose(policy_.get(), c);
  c.beam_prune = 0.5;
  LatticeDecoder tight(policy_.get(), c);
  c.beam_speculative_draft = 12;
  LatticeDecoder tight_spec(policy_.get(), c);
  const LatticeSpec L = policy_->info().lattice;
  for (std::size_t i = 0; i < golden_->cases.size(); ++i) {
    const auto& gc = golden_->cases[i];
    DecodeResult a, b, d;
    ASSERT_TRUE(loose.Decode(gc.request, &a).ok());
    EXPECT_EQ(a.path, gc.beam_path) << "case " << i;
    ASSERT_TRUE(tight.Decode(gc.request, &b).ok());
    ASSERT_TRUE(tight_spec.Decode(gc.request, &d).ok());
    EXPECT_EQ(d.path, b.path) << "case " << i;
    EXPECT_EQ(d.terminated, b.terminated) << "case " << i;
    EXPECT_LE(d.steps, b.steps);
    Cell prev = gc.request.start;
    for (const Cell& cell : b.path) {
      ASSERT_TRUE(L.in_bounds(cell) && golden_->free[L.flat(cell)]);
      ASSERT_EQ(std::abs(cell[0] - prev[0]) + std::abs(cell[1] - prev[1]) + std::abs(cell[2] - prev[2]), 1);
      prev = cell;
    }
  }
}

// On the shipped (embedded) model, straight runs are verified in one call: an empty-scene reach
// takes far fewer policy calls than moves, and the path still equals one-token greedy.
TEST(SpeculativeGreedy, ShippedModelVerifiesStraightRunsInOneCall) {
  testing::ShippedOpenReach reach;
  ASSERT_NO_FATAL_FAILURE(testing::LoadShippedOpenReach(&reach));
  const std::unique_ptr<OnnxPolicy>& policy = reach.policy;
  const DecodeRequest& req = reach.request;
  LatticeDecoder::Config c;
  c.mode = LatticeDecoder::Mode::kGreedy;
  c.speculative_draft = 0;
  LatticeDecoder plain(policy.get(), c);
  c.speculative_draft = 12;
  c.draft_source = LatticeDecoder::Config::DraftSource::kStraight;
  LatticeDecoder straight(policy.get(), c);
  c.draft_source = LatticeDecoder::Config::DraftSource::kManhattan;
  LatticeDecoder manhattan(policy.get(), c);
  DecodeResult a, b, m;
  ASSERT_TRUE(plain.Decode(req, &a).ok());
  ASSERT_TRUE(straight.Decode(req, &b).ok());
  ASSERT_TRUE(manhattan.Decode(req, &m).ok());
  EXPECT_EQ(a.path, b.path);
  EXPECT_EQ(a.path, m.path);
  EXPECT_EQ(a.terminated, b.terminated);
  EXPECT_EQ(a.terminated, m.terminated);
  ASSERT_FALSE(a.path.empty());
  EXPECT_EQ(a.path.back(), req.waypoints.back());
  std::printf("reach of %zu moves: %d policy calls one-token, %d straight draft, %d manhattan draft "
              "(%.1f / %.1f / %.1f ms)\n",
              a.path.size(), a.steps, b.steps, m.steps, a.wall_ms, b.wall_ms, m.wall_ms);
  EXPECT_LE(b.steps * 3, a.steps);
  // The free-space expert path drafts the turns too: fewer calls than straight runs alone.
  EXPECT_LT(m.steps, b.steps);
}

// The embedded (shipped) model and its golden file (pathformer.golden on models/pathformer.onnx).
void LoadShippedWithGolden(std::unique_ptr<OnnxPolicy>* policy, std::unique_ptr<GoldenTiny>* golden) {
  ASSERT_NO_FATAL_FAILURE(testing::LoadShippedPolicy(policy));
  *golden = std::make_unique<GoldenTiny>();
  ASSERT_TRUE(testing::LoadGolden("golden_default.json", golden->get()));
}

// The shipped model's graph has the `remaining` output and its decoder defaults rank the beam
// by it: C++ reproduces the Python golden paths (pathformer.golden on models/pathformer.onnx),
// for the one-token beam and the speculative beam alike.
TEST(ValueGuidedBeam, ShippedModelMatchesPythonGolden) {
  std::unique_ptr<OnnxPolicy> policy;
  std::unique_ptr<GoldenTiny> golden;
  LoadShippedWithGolden(&policy, &golden);
  if (::testing::Test::HasFatalFailure()) return;
  ASSERT_TRUE(policy->info().has_remaining);
  EXPECT_GT(policy->info().decode.value_weight, 0.0);
  EXPECT_DOUBLE_EQ(policy->info().decode.value_weight, golden->value_weight);
  EXPECT_GT(policy->info().decode.turn_penalty, 0.0);
  EXPECT_DOUBLE_EQ(policy->info().decode.turn_penalty, golden->turn_penalty);
  EXPECT_EQ(policy->info().decode.select == BeamSelect::kShortest ? "shortest" : "score", golden->select);
  EXPECT_EQ(policy->info().decode.merge, golden->merge);
  EXPECT_TRUE(policy->info().decode.merge);
  EXPECT_EQ(policy->info().decode.leg_stop, golden->leg_stop);
  EXPECT_TRUE(policy->info().decode.leg_stop);
  EXPECT_EQ(policy->info().decode.closed, golden->closed);
  EXPECT_TRUE(policy->info().decode.closed);
  LatticeDecoder::Config c;
  c.t_max = golden->t_max;
  c.mode = LatticeDecoder::Mode::kGreedy;
  LatticeDecoder greedy(policy.get(), c);
  c.mode = LatticeDecoder::Mode::kBeam;
  LatticeDecoder beam(policy.get(), c);
  c.beam_speculative_draft = 12;
  LatticeDecoder beam_spec(policy.get(), c);
  c.beam_speculative_draft = 0;
  c.value_weight = 0.0;
  LatticeDecoder beam_plain(policy.get(), c);
  int differs_without_value = 0;
  for (std::size_t i = 0; i < golden->cases.size(); ++i) {
    const auto& gc = golden->cases[i];
    DecodeResult g, b, bs, b0;
    ASSERT_TRUE(greedy.Decode(gc.request, &g).ok());
    ASSERT_TRUE(beam.Decode(gc.request, &b).ok());
    ASSERT_TRUE(beam_spec.Decode(gc.request, &bs).ok());
    ASSERT_TRUE(beam_plain.Decode(gc.request, &b0).ok());
    EXPECT_EQ(g.path, gc.greedy_path) << "case " << i;
    EXPECT_EQ(b.path, gc.beam_path) << "case " << i << "\n got " << Str(b.path) << "\nwant " << Str(gc.beam_path);
    EXPECT_EQ(b.terminated, gc.beam_terminated) << "case " << i;
    EXPECT_EQ(bs.path, gc.beam_path) << "speculative, case " << i;
    differs_without_value += b0.path != b.path;
  }
  std::printf("golden_default: %zu cases, %d decode differently with value_weight 0\n",
              golden->cases.size(), differs_without_value);
}

// The shipped model's exported beam (every rule its metadata's default) up to t_max steps.
LatticeDecoder::Config ShippedBeamConfig(int t_max) {
  LatticeDecoder::Config c;
  c.t_max = t_max;
  c.mode = LatticeDecoder::Mode::kBeam;
  return c;
}

// The rollout beam (the shipped default): each live hypothesis valued by its greedy rollout's
// cost, run on a copy of the beam's rows; it needs a value weight, and a graph exported with it;
// off, the beam ranks by the head again and runs no rollout.
TEST(RolloutBeam, ShippedDefaultRunsRolloutsAndNeedsAValueWeight) {
  std::unique_ptr<OnnxPolicy> policy;
  std::unique_ptr<GoldenTiny> golden;
  LoadShippedWithGolden(&policy, &golden);
  if (::testing::Test::HasFatalFailure()) return;
  EXPECT_TRUE(policy->info().decode.rollout);
  EXPECT_GT(policy->info().decode.rollout_slack_factor, 0);
  EXPECT_DOUBLE_EQ(policy->info().decode.rollout_turn_cost, 5.0);  // the head's unit (value_turn_cost)
  LatticeDecoder::Config c = ShippedBeamConfig(golden->t_max);
  LatticeDecoder rollout(policy.get(), c);
  EXPECT_TRUE(rollout.rollout());
  c.rollout = false;
  LatticeDecoder head(policy.get(), c);
  int calls = 0;
  for (const auto& gc : golden->cases) {
    DecodeResult r, h;
    ASSERT_TRUE(rollout.Decode(gc.request, &r).ok());
    ASSERT_TRUE(head.Decode(gc.request, &h).ok());
    EXPECT_EQ(r.path, gc.beam_path);
    EXPECT_EQ(h.rollout_calls, 0);
    EXPECT_LT(r.rollout_calls, r.steps);
    calls += r.rollout_calls;
  }
  EXPECT_GT(calls, 0);
  c.rollout = true;
  c.value_weight = 0.0;
  DecodeResult r;
  Status s = LatticeDecoder(policy.get(), c).Decode(golden->cases[0].request, &r);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("rollout needs value_weight"), std::string::npos) << s.message();
  c.value_weight = 0.15;
  c.rollout_tau = -1.0;
  s = LatticeDecoder(policy.get(), c).Decode(golden->cases[0].request, &r);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
}

// leg_best (the shipped default): on the golden requests where it changes the Python beam's path
// (pathformer.golden --leg-best-case final / restart) the C++ beam takes the same rollout
// completion, as the answer on the final leg or by restarting from it on an earlier leg, and
// without it returns the Python beam's other path; it needs the rollout.
TEST(RolloutBeam, LegBestTakesTheSameCompletionAsPython) {
  std::unique_ptr<OnnxPolicy> policy;
  ASSERT_NO_FATAL_FAILURE(testing::LoadShippedPolicy(&policy));
  EXPECT_TRUE(policy->info().decode.leg_best);
  for (const char* name : {"golden_leg_best.json", "golden_leg_restart.json"}) {
    SCOPED_TRACE(name);
    auto golden = std::make_unique<GoldenTiny>();
    ASSERT_TRUE(testing::LoadGolden(name, golden.get()));
    ASSERT_EQ(golden->cases.size(), 1u);
    const auto& gc = golden->cases[0];
    ASSERT_FALSE(gc.beam_path_no_leg_best.empty());
    LatticeDecoder::Config c = ShippedBeamConfig(golden->t_max);
    LatticeDecoder with(policy.get(), c);
    EXPECT_TRUE(with.leg_best());
    c.leg_best = false;
    LatticeDecoder without(policy.get(), c);
    DecodeResult a, b;
    ASSERT_TRUE(with.Decode(gc.request, &a).ok());
    ASSERT_TRUE(without.Decode(gc.request, &b).ok());
    EXPECT_TRUE(a.terminated);
    EXPECT_EQ(a.path, gc.beam_path);
    EXPECT_EQ(b.path, gc.beam_path_no_leg_best);
    EXPECT_NE(a.path, b.path);
    EXPECT_LE(a.path.size(), b.path.size());
    EXPECT_EQ(b.leg_restarts, 0);
    // the final leg's completion is the answer (no restart); an earlier leg's restarts the beam
    EXPECT_EQ(a.leg_restarts > 0, gc.request.waypoints.size() > 1) << a.leg_restarts;
  }
  LatticeDecoder::Config c;
  c.mode = LatticeDecoder::Mode::kBeam;
  c.rollout = false;
  EXPECT_FALSE(LatticeDecoder(policy.get(), c).leg_best());  // the runtime's retry beam: off
  c.leg_best = true;
  auto golden = std::make_unique<GoldenTiny>();
  ASSERT_TRUE(testing::LoadGolden("golden_leg_best.json", golden.get()));
  DecodeResult r;
  Status s = LatticeDecoder(policy.get(), c).Decode(golden->cases[0].request, &r);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("leg_best needs rollout"), std::string::npos) << s.message();
}

// value_weight > 0 needs the graph's `remaining` output: the tiny model predates it.
TEST_F(LatticeDecoderTest, ValueWeightNeedsTheRemainingOutput) {
  EXPECT_FALSE(policy_->info().has_remaining);
  EXPECT_DOUBLE_EQ(policy_->info().decode.value_weight, 0.0);
  const auto& gc = golden_->cases[0];
  LatticeDecoder::Config c = Cfg(LatticeDecoder::Mode::kBeam);
  c.value_weight = 0.15;
  DecodeResult r;
  Status s = LatticeDecoder(policy_.get(), c).Decode(gc.request, &r);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
  EXPECT_NE(s.message().find("remaining"), std::string::npos) << s.message();
  c.value_weight = -1.0;
  s = LatticeDecoder(policy_.get(), c).Decode(gc.request, &r);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  // Greedy ignores the weight (it takes the masked argmax).
  c = Cfg(LatticeDecoder::Mode::kGreedy);
  c.value_weight = 0.15;
  s = LatticeDecoder(policy_.get(), c).Decode(gc.request, &r);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(r.path, gc.greedy_path);
}

int Turns(const Cell& start, const std::vector<Cell>& path) {
  int turns = 0;
  for (std::size_t i = 1; i < path.size(); ++i) {
    const Cell& a = i >= 2 ? path[i - 2] : start;
    const Cell& b = path[i - 1];
    const Cell& c = path[i];
    turns += (b[0] - a[0] != c[0] - b[0]) || (b[1] - a[1] != c[1] - b[1]) || (b[2] - a[2] != c[2] - b[2]);
  }
  return turns;
}

// select = kShortest runs the same beam as kScore up to its first finish and returns one of the
// hypotheses finishing there: never longer than the kScore path, terminated whenever kScore is,
// in no more policy calls (the shipped model on its golden requests; the tiny model's beams do
// not finish within the golden t_max).
TEST(LatticeDecoderSelect, ShortestStopsAtTheFirstFinish) {
  std::unique_ptr<OnnxPolicy> policy;
  std::unique_ptr<GoldenTiny> golden;
  LoadShippedWithGolden(&policy, &golden);
  if (::testing::Test::HasFatalFailure()) return;
  LatticeDecoder::Config cs;
  cs.mode = LatticeDecoder::Mode::kBeam;
  cs.t_max = golden->t_max;
  cs.select = BeamSelect::kScore;
  LatticeDecoder::Config cf = cs;
  cf.select = BeamSelect::kShortest;
  LatticeDecoder by_score(policy.get(), cs), shortest(policy.get(), cf);
  EXPECT_EQ(shortest.select(), BeamSelect::kShortest);
  EXPECT_EQ(by_score.select(), BeamSelect::kScore);
  int terminated = 0;
  for (std::size_t i = 0; i < golden->cases.size(); ++i) {
    const auto& c = golden->cases[i];
    DecodeResult rs, rf;
    ASSERT_TRUE(by_score.Decode(c.request, &rs).ok());
    ASSERT_TRUE(shortest.Decode(c.request, &rf).ok());
    EXPECT_EQ(golden->select == "shortest" ? rf.path : rs.path, c.beam_path) << "case " << i;
    if (!rs.terminated) continue;
    ++terminated;
    EXPECT_TRUE(rf.terminated) << "case " << i;
    EXPECT_LE(rf.path.size(), rs.path.size()) << "case " << i;
    // in no more beam steps (the rollouts' calls depend on which hypotheses the beam holds)
    EXPECT_LE(rf.steps - rf.rollout_calls, rs.steps - rs.rollout_calls) << "case " << i;
    EXPECT_EQ(rf.path.back(), c.request.waypoints.back()) << "case " << i;
  }
  EXPECT_EQ(terminated, static_cast<int>(golden->cases.size()));
}

// merge (one hypothesis per state), leg_stop (each leg stops at its first finish) and closed (a
// closed set per leg) are the shipped model's defaults with select kShortest, off by default with
// kScore, errors when asked for with kScore (closed: without leg_stop; dominance, merge across
// arriving moves, not a default: without merge), and ignored by greedy.
TEST(LatticeDecoderSelect, MergeLegStopAndClosedNeedShortestAndAreTheShippedDefaults) {
  std::unique_ptr<OnnxPolicy> policy;
  std::unique_ptr<GoldenTiny> golden;
  LoadShippedWithGolden(&policy, &golden);
  if (::testing::Test::HasFatalFailure()) return;
  const DecodeRequest& req = golden->cases[0].request;
  LatticeDecoder::Config c;
  c.mode = LatticeDecoder::Mode::kBeam;
  c.t_max = golden->t_max;
  EXPECT_TRUE(LatticeDecoder(policy.get(), c).merge());
  EXPECT_TRUE(LatticeDecoder(policy.get(), c).leg_stop());
  EXPECT_TRUE(LatticeDecoder(policy.get(), c).closed());
  // Dominance: measured and not adopted (decode.EXPORT_DOMINANCE), so off in the shipped file;
  // asked for, it runs with merge and is an error without it.
  EXPECT_FALSE(policy->info().decode.dominance);
  EXPECT_FALSE(LatticeDecoder(policy.get(), c).dominance());
  c.dominance = true;
  DecodeResult rd;
  LatticeDecoder dominant(policy.get(), c);
  EXPECT_TRUE(dominant.dominance());
  ASSERT_TRUE(dominant.Decode(req, &rd).ok());
  EXPECT_TRUE(rd.terminated);
  EXPECT_EQ(rd.path.back(), req.waypoints.back());
  c.merge = false;
  Status sd = LatticeDecoder(policy.get(), c).Decode(req, &rd);
  EXPECT_EQ(sd.code(), StatusCode::kInvalidArgument) << sd.ToString();
  EXPECT_NE(sd.message().find("dominance needs merge"), std::string::npos) << sd.message();
  c.dominance.reset();
  c.merge.reset();
  c.leg_stop = false;
  EXPECT_FALSE(LatticeDecoder(policy.get(), c).closed());
  c.closed = true;
  DecodeResult r;
  Status s = LatticeDecoder(policy.get(), c).Decode(req, &r);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("closed needs leg_stop"), std::string::npos) << s.message();
  c.closed.reset();
  c.leg_stop.reset();
  c.select = BeamSelect::kScore;
  EXPECT_FALSE(LatticeDecoder(policy.get(), c).merge());
  EXPECT_FALSE(LatticeDecoder(policy.get(), c).leg_stop());
  EXPECT_FALSE(LatticeDecoder(policy.get(), c).closed());
  c.merge = true;
  s = LatticeDecoder(policy.get(), c).Decode(req, &r);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("merge"), std::string::npos) << s.message();
  c.merge = false;
  c.leg_stop = true;
  s = LatticeDecoder(policy.get(), c).Decode(req, &r);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("leg_stop"), std::string::npos) << s.message();
  c.merge = true;
  c.mode = LatticeDecoder::Mode::kGreedy;
  LatticeDecoder greedy(policy.get(), c);
  EXPECT_FALSE(greedy.merge());
  EXPECT_FALSE(greedy.leg_stop());
  EXPECT_FALSE(greedy.closed());
  EXPECT_FALSE(greedy.dominance());
  ASSERT_TRUE(greedy.Decode(req, &r).ok());
  EXPECT_EQ(r.path, golden->cases[0].greedy_path);
}

// The turn penalty is validated, is ignored by greedy, 0 reproduces the golden beam, and a large
// one makes the beam prefer straighter paths.
TEST_F(LatticeDecoderTest, TurnPenalty) {
  EXPECT_DOUBLE_EQ(policy_->info().decode.turn_penalty, 0.0);  // the tiny model predates it
  const auto& gc = golden_->cases[0];
  DecodeResult r;
  for (double bad : {-0.5, std::nan(""), std::numeric_limits<double>::infinity()}) {
    LatticeDecoder::Config c = Cfg(LatticeDecoder::Mode::kBeam);
    c.turn_penalty = bad;
    Status s = LatticeDecoder(policy_.get(), c).Decode(gc.request, &r);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << bad << ": " << s.ToString();
    EXPECT_NE(s.message().find("turn_penalty"), std::string::npos) << s.message();
  }
  LatticeDecoder::Config g = Cfg(LatticeDecoder::Mode::kGreedy);
  g.turn_penalty = 3.0;
  LatticeDecoder::Config b0 = Cfg(LatticeDecoder::Mode::kBeam);
  b0.turn_penalty = 0.0;
  LatticeDecoder::Config b9 = b0;
  b9.turn_penalty = 9.0;
  LatticeDecoder greedy(policy_.get(), g), plain(policy_.get(), b0), straight(policy_.get(), b9);
  int turns_plain = 0, turns_straight = 0;
  for (std::size_t i = 0; i < golden_->cases.size(); ++i) {
    const auto& c = golden_->cases[i];
    DecodeResult rg, r0, r9;
    ASSERT_TRUE(greedy.Decode(c.request, &rg).ok());
    ASSERT_TRUE(plain.Decode(c.request, &r0).ok());
    ASSERT_TRUE(straight.Decode(c.request, &r9).ok());
    EXPECT_EQ(rg.path, c.greedy_path) << "case " << i;
    EXPECT_EQ(r0.path, c.beam_path) << "case " << i;
    turns_plain += Turns(c.request.start, r0.path);
    turns_straight += Turns(c.request.start, r9.path);
  }
  std::printf("turns over the golden beams: %d plain, %d with 9 nats per turn\n", turns_plain,
              turns_straight);
  EXPECT_LT(turns_straight, turns_plain);
}

TEST_F(LatticeDecoderTest, PerStepCostIsFlat) {
  LatticeDecoder::Config c = Cfg(LatticeDecoder::Mode::kGreedy);
  c.t_max = policy_->max_steps();
  c.record_step_times = true;
  LatticeDecoder dec(policy_.get(), c);
  DecodeResult r;
  ASSERT_TRUE(dec.Decode(golden_->cases[0].request, &r).ok());
  ASSERT_GT(r.step_ms.size(), 70u);
  auto median = [&](std::size_t lo, std::size_t hi) {
    std::vector<double> v(r.step_ms.begin() + lo, r.step_ms.begin() + hi);
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  std::printf("greedy per-step policy time (median of 9): t=10 %.3f ms, t=60 %.3f ms", median(6, 15),
              median(56, 65));
  if (r.step_ms.size() >= 250) std::printf(", t=245 %.3f ms", median(241, 250));
  std::printf("; first step (prefix) %.3f ms; %d steps in %.1f ms\n", r.step_ms[0], r.steps, r.wall_ms);

  c.mode = LatticeDecoder::Mode::kBeam;
  LatticeDecoder beam(policy_.get(), c);
  ASSERT_TRUE(beam.Decode(golden_->cases[0].request, &r).ok());
  if (r.step_ms.size() > 65) {
    std::printf("beam-5 per-step policy time (median of 9): t=10 %.3f ms, t=60 %.3f ms; %d steps in %.1f ms\n",
                median(6, 15), median(56, 65), r.steps, r.wall_ms);
  }
}

TEST_F(LatticeDecoderTest, RejectsBadRequests) {
  LatticeDecoder dec(policy_.get(), Cfg(LatticeDecoder::Mode::kGreedy));
  const LatticeSpec L = policy_->info().lattice;
  DecodeResult r;
  DecodeRequest req = golden_->cases[0].request;
  // start on a blocked cell
  int blocked = -1;
  for (int i = 0; i < L.num_cells() && blocked < 0; ++i) {
    if (!golden_->free[i]) blocked = i;
  }
  ASSERT_GE(blocked, 0);
  req.start = L.unflat(blocked);
  Status s = dec.Decode(req, &r);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange) << s.ToString();
  EXPECT_NE(s.message().find("start"), std::string::npos);
  req.start = {0, 0, 40};  // outside the lattice
  EXPECT_EQ(dec.Decode(req, &r).code(), StatusCode::kOutOfRange);
  req = golden_->cases[0].request;
  req.waypoints.back() = L.unflat(blocked);
  EXPECT_EQ(dec.Decode(req, &r).code(), StatusCode::kOutOfRange);
  req = golden_->cases[0].request;
  req.waypoints.clear();
  req.phases.clear();
  EXPECT_EQ(dec.Decode(req, &r).code(), StatusCode::kInvalidArgument);
  req = golden_->cases[0].request;
  req.phases.pop_back();
  EXPECT_EQ(dec.Decode(req, &r).code(), StatusCode::kInvalidArgument);
  req = golden_->cases[0].request;
  req.task = 9;
  EXPECT_EQ(dec.Decode(req, &r).code(), StatusCode::kInvalidArgument);
  std::vector<std::uint8_t> small(100, 1);
  req = golden_->cases[0].request;
  req.free = &small;
  EXPECT_EQ(dec.Decode(req, &r).code(), StatusCode::kInvalidArgument);
}

TEST_F(LatticeDecoderTest, RejectsConfigBeyondPolicyReservation) {
  LatticeDecoder::Config c = Cfg(LatticeDecoder::Mode::kBeam);
  c.beam = policy_->max_batch() + 1;
  LatticeDecoder wide(policy_.get(), c);
  DecodeResult r;
  EXPECT_EQ(wide.Decode(golden_->cases[0].request, &r).code(), StatusCode::kFailedPrecondition);
  c = Cfg(LatticeDecoder::Mode::kGreedy);
  c.t_max = policy_->max_steps() + 1;
  LatticeDecoder longer(policy_.get(), c);
  EXPECT_EQ(longer.Decode(golden_->cases[0].request, &r).code(), StatusCode::kFailedPrecondition);
}

// A start sealed in by blocked cells: Python's argmax over an all -inf row picks move 0 (+z),
// the decoder does the same (so parity holds) and the result is not a valid plan.
TEST_F(LatticeDecoderTest, DeadEndFollowsPythonArgmax) {
  const LatticeSpec L = policy_->info().lattice;
  std::vector<std::uint8_t> free(L.num_cells(), 0);
  const Cell start{10, 0, 10}, goal{10, 0, 11};
  free[L.flat(start)] = 1;
  free[L.flat({12, 0, 10})] = 1;
  LatticeDecoder dec(policy_.get(), Cfg(LatticeDecoder::Mode::kGreedy));
  DecodeRequest req;
  req.free = &free;
  req.start = start;
  req.waypoints = {{12, 0, 10}};
  req.phases = {0};
  req.task = 0;
  DecodeResult r;
  ASSERT_TRUE(dec.Decode(req, &r).ok());
  ASSERT_FALSE(r.path.empty());
  EXPECT_EQ(r.path[0], goal);
  EXPECT_FALSE(r.terminated);
  LatticeDecoder beam(policy_.get(), Cfg(LatticeDecoder::Mode::kBeam));
  ASSERT_TRUE(beam.Decode(req, &r).ok());  // no candidates at all: stops with an empty path
  EXPECT_TRUE(r.path.empty());
  EXPECT_FALSE(r.terminated);
  EXPECT_EQ(r.steps, 1);
}

// A cul-de-sac: from the start only +x is free, for three cells, and the goal is cut off, so
// every way on turns back into cells the beam has been through. The closed beam keeps its closed
// candidates at such a dead end and wanders back (a path with a cycle, many steps); with
// stop_at_dead_end it ends on the step where every candidate is closed, with the cycle-free
// prefix, unterminated, one token per call or speculative alike.
TEST_F(LatticeDecoderTest, StopAtDeadEndEndsTheClosedBeamThatComesBack) {
  const LatticeSpec L = policy_->info().lattice;
  std::vector<std::uint8_t> free(L.num_cells(), 0);
  const Cell start{0, 0, 10};
  const std::vector<Cell> corridor = {{1, 0, 10}, {2, 0, 10}, {3, 0, 10}};
  free[L.flat(start)] = 1;
  for (const Cell& c : corridor) free[L.flat(c)] = 1;
  const Cell goal{10, 0, 10};
  free[L.flat(goal)] = 1;
  DecodeRequest req;
  req.free = &free;
  req.start = start;
  req.waypoints = {goal};
  req.phases = {0};
  req.task = 0;
  auto has_cycle = [](const std::vector<Cell>& p) {
    std::vector<Cell> sorted = p;
    std::sort(sorted.begin(), sorted.end());
    return std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end();
  };
  LatticeDecoder::Config b = Cfg(LatticeDecoder::Mode::kBeam);
  b.select = BeamSelect::kShortest;
  b.merge = true;
  b.leg_stop = true;
  b.closed = true;
  DecodeResult r;
  LatticeDecoder wanders(policy_.get(), b);
  ASSERT_TRUE(wanders.Decode(req, &r).ok());
  EXPECT_TRUE(has_cycle(r.path));
  EXPECT_GT(r.steps, 10);
  b.stop_at_dead_end = true;
  for (int draft : {0, 12}) {
    b.beam_speculative_draft = draft;
    LatticeDecoder beam(policy_.get(), b);
    for (int rep = 0; rep < 2; ++rep) {  // a second decode starts afresh
      ASSERT_TRUE(beam.Decode(req, &r).ok());
      EXPECT_EQ(Str(r.path), Str(corridor)) << "draft " << draft;
      EXPECT_FALSE(r.terminated);
      EXPECT_LE(r.steps, 4) << "draft " << draft;
    }
  }
  // The greedy decoder has no closed set: the option leaves it as it is.
  LatticeDecoder::Config g = Cfg(LatticeDecoder::Mode::kGreedy);
  LatticeDecoder greedy(policy_.get(), g);
  DecodeResult plain;
  ASSERT_TRUE(greedy.Decode(req, &plain).ok());
  g.stop_at_dead_end = true;
  LatticeDecoder greedy_stop(policy_.get(), g);
  ASSERT_TRUE(greedy_stop.Decode(req, &r).ok());
  EXPECT_EQ(r.path, plain.path);
}

TEST(AdvanceGoal, SkipsReachedWaypointsButNotTheLast) {
  const std::vector<Cell> w = {{1, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  EXPECT_EQ(AdvanceGoal({0, 0, 0}, 0, w), 0);
  EXPECT_EQ(AdvanceGoal({1, 0, 0}, 0, w), 2);
  EXPECT_EQ(AdvanceGoal({2, 0, 0}, 2, w), 2);
  EXPECT_EQ(AdvanceGoal({2, 0, 0}, 0, w), 0);
}

}  // namespace
}  // namespace pathformer
