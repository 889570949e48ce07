// LatticeDecoder beam search: the golden beams (tiny model, and the shipped model's value-guided
// beam), pruning, select shortest with merge / leg_stop / closed, the turn penalty, stop_at_dead_end.
#include "pathformer/planning/lattice_decoder.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "lattice_decoder_fixture.h"

namespace pathformer {
namespace {

using testing::GoldenTiny;
using testing::LatticeDecoderTest;
using testing::LoadShippedWithGolden;
using testing::Str;
using testing::Turns;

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
// kScore, errors when asked for with kScore (closed: without leg_stop), and ignored by greedy.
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

}  // namespace
}  // namespace pathformer
