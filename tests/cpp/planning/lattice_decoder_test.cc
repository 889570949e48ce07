// LatticeDecoder: greedy against the golden file, the legality of masked paths, reuse, request and
// configuration checks, the dead end, the KV cache's reuse per step, AdvanceGoal.
#include "pathformer/planning/lattice_decoder.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "lattice_decoder_fixture.h"

namespace pathformer {
namespace {

using testing::GoldenTiny;
using testing::LatticeDecoderTest;
using testing::Str;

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

// The KV cache is reused: every step feeds one new token per row and attends over the cached
// ones, so after S steps the cache holds the scene prefix + S tokens (re-feeding the history
// would grow it quadratically; a cache dropped between steps would leave prefix + 1), for greedy
// over the full t_max and for the beam (one token per live row). The per-step policy time is
// printed, not asserted (a timing).
TEST_F(LatticeDecoderTest, PerStepCostIsFlat) {
  LatticeDecoder::Config c = Cfg(LatticeDecoder::Mode::kGreedy);
  c.t_max = policy_->max_steps();
  c.record_step_times = true;
  LatticeDecoder dec(policy_.get(), c);
  DecodeResult r;
  ASSERT_TRUE(dec.Decode(golden_->cases[0].request, &r).ok());
  ASSERT_GT(r.step_ms.size(), 70u);
  const int prefix = policy_->info().n_prefix;
  EXPECT_EQ(static_cast<int>(r.step_ms.size()), r.steps);  // one policy call per step
  EXPECT_EQ(policy_->cache_len(), prefix + r.steps);
  EXPECT_EQ(policy_->cache_batch(), 1);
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
  EXPECT_EQ(static_cast<int>(r.step_ms.size()), r.steps);
  // The last step's expansion does not reorder the cache (it is not read again): it holds the
  // rows of the last call, each with the prefix + one token per step.
  EXPECT_EQ(policy_->cache_len(), prefix + r.steps);
  EXPECT_GE(policy_->cache_batch(), 1);
  EXPECT_LE(policy_->cache_batch(), beam.beam());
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

TEST(AdvanceGoal, SkipsReachedWaypointsButNotTheLast) {
  const std::vector<Cell> w = {{1, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  EXPECT_EQ(AdvanceGoal({0, 0, 0}, 0, w), 0);
  EXPECT_EQ(AdvanceGoal({1, 0, 0}, 0, w), 2);
  EXPECT_EQ(AdvanceGoal({2, 0, 0}, 2, w), 2);
  EXPECT_EQ(AdvanceGoal({2, 0, 0}, 0, w), 0);
}

}  // namespace
}  // namespace pathformer
