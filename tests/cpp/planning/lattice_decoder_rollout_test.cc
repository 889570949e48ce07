// LatticeDecoder rollout beam (the shipped default): rollouts run and need a value weight; leg_best
// takes the same completion as the Python beam.
#include "pathformer/planning/lattice_decoder.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "lattice_decoder_fixture.h"

namespace pathformer {
namespace {

using testing::GoldenTiny;
using testing::LoadShippedWithGolden;
using testing::ShippedBeamConfig;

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

}  // namespace
}  // namespace pathformer
