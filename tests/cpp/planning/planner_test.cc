#include "pathformer/planning/planner.h"

#include <gtest/gtest.h>

#include <memory>

#include "../policy/golden_tiny.h"
#include "pathformer/planning/path_metrics.h"
#include "shipped_open_reach.h"

namespace pathformer {
namespace {

using testing::GoldenTiny;

TEST(PlanLattice, FallsBackToAStarWhenTheModelFails) {
  GoldenTiny g;
  ASSERT_TRUE(testing::LoadGoldenTiny(&g));
  std::unique_ptr<OnnxPolicy> policy;
  ASSERT_TRUE(OnnxPolicy::LoadFromFile(testing::TinyModelPath(), {}, &policy).ok());
  LatticeDecoder::Config c;
  c.mode = LatticeDecoder::Mode::kGreedy;
  c.t_max = g.t_max;
  LatticeDecoder dec(policy.get(), c);
  AStarPlanner astar(policy->info().lattice);
  for (const auto& gc : g.cases) {
    PlanResult r;
    Status s = PlanLattice(&dec, &astar, gc.request, &r);
    ASSERT_TRUE(s.ok()) << s.ToString();
    // the barely trained tiny model never finishes these tasks (golden: not terminated)
    EXPECT_EQ(r.decode.path, gc.greedy_path) << "the model's own output is kept unchanged";
    EXPECT_FALSE(r.model_success);
    EXPECT_TRUE(r.used_fallback);
    EXPECT_TRUE(IsSuccessfulPath(gc.request.start, r.path, gc.request.waypoints, &g.free,
                                 policy->info().lattice));
    ASSERT_LE(r.model_prefix_len, static_cast<int>(r.path.size()));
    for (int i = 0; i < r.model_prefix_len; ++i) EXPECT_EQ(r.path[i], gc.greedy_path[i]);
  }
}

TEST(PlanLattice, ModelSuccessNeedsNoFallback) {
  // A fake "model" path cannot be injected, so check with a one-cell task the tiny model solves:
  // start next to the goal in an open box; whatever the model does, a success is kept verbatim
  // and a failure falls back. Both branches must give a successful plan.
  GoldenTiny g;
  ASSERT_TRUE(testing::LoadGoldenTiny(&g));
  std::unique_ptr<OnnxPolicy> policy;
  ASSERT_TRUE(OnnxPolicy::LoadFromFile(testing::TinyModelPath(), {}, &policy).ok());
  LatticeDecoder::Config c;
  c.mode = LatticeDecoder::Mode::kBeam;
  c.t_max = 16;
  LatticeDecoder dec(policy.get(), c);
  const LatticeSpec L = policy->info().lattice;
  AStarPlanner astar(L);
  DecodeRequest req = g.cases[0].request;
  req.waypoints = {g.cases[0].greedy_path[1]};
  req.phases = {0};
  req.task = 0;
  req.start = g.cases[0].greedy_path[0];
  PlanResult r;
  ASSERT_TRUE(PlanLattice(&dec, &astar, req, &r).ok());
  EXPECT_TRUE(IsSuccessfulPath(req.start, r.path, req.waypoints, &g.free, L));
  EXPECT_EQ(r.used_fallback, !r.model_success);
  if (r.model_success) {
    EXPECT_EQ(r.path, r.decode.path);
  }
}

TEST(PlanLattice, UnreachableWaypointIsNoSolution) {
  GoldenTiny g;
  ASSERT_TRUE(testing::LoadGoldenTiny(&g));
  std::unique_ptr<OnnxPolicy> policy;
  ASSERT_TRUE(OnnxPolicy::LoadFromFile(testing::TinyModelPath(), {}, &policy).ok());
  const LatticeSpec L = policy->info().lattice;
  // seal the final waypoint of case 0 in by blocking its six neighbours
  std::vector<std::uint8_t> free = g.free;
  DecodeRequest req = g.cases[0].request;
  req.free = &free;
  const Cell goal = req.waypoints.back();
  for (const auto& m : kMoves) {
    const Cell n{goal[0] + m[0], goal[1] + m[1], goal[2] + m[2]};
    if (L.in_bounds(n)) free[L.flat(n)] = 0;
  }
  LatticeDecoder::Config c;
  c.mode = LatticeDecoder::Mode::kGreedy;
  c.t_max = 8;
  LatticeDecoder dec(policy.get(), c);
  AStarPlanner astar(L);
  PlanResult r;
  Status s = PlanLattice(&dec, &astar, req, &r);
  EXPECT_EQ(s.code(), StatusCode::kNoSolution) << s.ToString();
  EXPECT_TRUE(r.used_fallback);
  EXPECT_TRUE(r.path.empty());
}

// The runtime's retry: a greedy decode that cannot finish (t_max 3 for a reach of ~30 moves) is
// decoded again by the shipped model's pruned speculative beam, whose path is then the plan
// (the model's, no A*); when the retry fails as well, A* completes it.
TEST(PlanLattice, BeamRetryRunsOnlyWhenTheFirstDecodeFails) {
  testing::ShippedOpenReach reach;
  ASSERT_NO_FATAL_FAILURE(testing::LoadShippedOpenReach(&reach));
  OnnxPolicy* policy = reach.policy.get();
  const LatticeSpec L = policy->info().lattice;
  const std::vector<std::uint8_t>& free = reach.free;
  const DecodeRequest& req = reach.request;
  LatticeDecoder::Config gc;
  gc.mode = LatticeDecoder::Mode::kGreedy;
  LatticeDecoder greedy(policy, gc);
  gc.t_max = 3;
  LatticeDecoder short_greedy(policy, gc);
  LatticeDecoder retry(policy, RetryBeamConfig(5));
  LatticeDecoder::Config rc = RetryBeamConfig(5);
  rc.t_max = 3;
  LatticeDecoder short_retry(policy, rc);
  AStarPlanner astar(L);

  PlanResult ok;  // greedy succeeds: the retry is not run
  ASSERT_TRUE(PlanLattice(&greedy, &astar, req, &ok, &retry).ok());
  EXPECT_TRUE(ok.model_success);
  EXPECT_FALSE(ok.used_retry);
  EXPECT_TRUE(ok.retry_decode.path.empty());

  PlanResult r;
  ASSERT_TRUE(PlanLattice(&short_greedy, &astar, req, &r, &retry).ok());
  EXPECT_LE(r.decode.path.size(), 3u);
  EXPECT_TRUE(r.used_retry);
  EXPECT_TRUE(r.model_success);
  EXPECT_FALSE(r.used_fallback);
  EXPECT_EQ(r.path, r.retry_decode.path);
  EXPECT_EQ(r.waypoints_by_model, 1);
  EXPECT_TRUE(IsSuccessfulPath(req.start, r.path, req.waypoints, &free, L));

  PlanResult f;
  ASSERT_TRUE(PlanLattice(&short_greedy, &astar, req, &f, &short_retry).ok());
  EXPECT_TRUE(f.used_retry);
  EXPECT_FALSE(f.model_success);
  EXPECT_TRUE(f.used_fallback);
  EXPECT_EQ(f.model_prefix_len, 0);  // neither decode reached the waypoint: all A*
  EXPECT_TRUE(IsSuccessfulPath(req.start, f.path, req.waypoints, &free, L));
}

}  // namespace
}  // namespace pathformer
