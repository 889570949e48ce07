#include "pathformer/planning/planner.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "../policy/golden_tiny.h"
#include "pathformer/planning/path_metrics.h"
#include "seeded_request.h"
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

// Where the model's own path succeeds, that path is the plan: no retry, no A* part, every cell
// the model's. The shipped model on its golden requests that its greedy decode solves (the golden
// file says which) and on an open reach; the same requests with t_max cut below the path's length
// make the model fail, and then the plan is the fallback's (the assertions above can fail).
TEST(PlanLattice, ModelSuccessNeedsNoFallback) {
  testing::ShippedOpenReach reach;
  ASSERT_NO_FATAL_FAILURE(testing::LoadShippedOpenReach(&reach));
  GoldenTiny g;
  ASSERT_TRUE(testing::LoadGolden("golden_default.json", &g));
  const LatticeSpec L = reach.policy->info().lattice;
  std::vector<DecodeRequest> solved;
  std::vector<std::vector<Cell>> want;
  for (const auto& gc : g.cases) {
    if (!IsSuccessfulPath(gc.request.start, gc.greedy_path, gc.request.waypoints, &g.free, L)) continue;
    solved.push_back(gc.request);
    want.push_back(gc.greedy_path);
  }
  ASSERT_GE(solved.size(), 2u) << "the golden file has too few requests the shipped greedy decode solves";
  LatticeDecoder::Config c = RuntimeDecoderConfig(LatticeDecoder::Mode::kGreedy);
  LatticeDecoder dec(reach.policy.get(), c);
  LatticeDecoder retry(reach.policy.get(), RetryBeamConfig(5));
  AStarPlanner astar(L);
  {
    DecodeResult open;
    ASSERT_TRUE(dec.Decode(reach.request, &open).ok());
    solved.push_back(reach.request);
    want.push_back(open.path);
  }
  for (std::size_t i = 0; i < solved.size(); ++i) {
    SCOPED_TRACE("request " + std::to_string(i));
    const DecodeRequest& req = solved[i];
    PlanResult r;
    ASSERT_TRUE(PlanLattice(&dec, &astar, req, &r, &retry).ok());
    EXPECT_TRUE(r.model_success);
    EXPECT_FALSE(r.used_fallback);
    EXPECT_FALSE(r.used_retry);
    EXPECT_EQ(r.path, want[i]);
    EXPECT_EQ(r.path, r.decode.path);
    EXPECT_EQ(r.model_prefix_len, static_cast<int>(r.path.size()));
    EXPECT_TRUE(IsSuccessfulPath(req.start, r.path, req.waypoints, req.free, L));

    // Cut below the path's length, neither decoder can finish: A* completes the plan.
    LatticeDecoder::Config cut = c;
    cut.t_max = static_cast<int>(want[i].size()) / 2;
    LatticeDecoder::Config cut_retry = RetryBeamConfig(5);
    cut_retry.t_max = cut.t_max;
    LatticeDecoder short_dec(reach.policy.get(), cut), short_retry(reach.policy.get(), cut_retry);
    PlanResult f;
    ASSERT_TRUE(PlanLattice(&short_dec, &astar, req, &f, &short_retry).ok());
    EXPECT_FALSE(f.model_success);
    EXPECT_TRUE(f.used_fallback);
    EXPECT_TRUE(f.used_retry);
    EXPECT_LT(f.model_prefix_len, static_cast<int>(f.path.size()));
    EXPECT_TRUE(IsSuccessfulPath(req.start, f.path, req.waypoints, req.free, L));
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

// The detour test is geometry only: the path's cells against the L1 length from the start
// through the waypoints, with the ratio and the slack of PlanLatticeOptions.
TEST(PlanLattice, DetourIsJudgedAgainstTheWaypointsL1Length) {
  DecodeRequest req;
  req.start = {0, 0, 0};
  req.waypoints = {{5, 0, 0}, {5, 3, 0}, {5, 3, -2}};
  EXPECT_EQ(WaypointL1Cells(req), 10);
  PlanLatticeOptions o;  // 1.2 x 10 + 2 = 14
  o.detour_ratio = 1.2;
  EXPECT_FALSE(IsDetour(req, 10, o));
  EXPECT_FALSE(IsDetour(req, 14, o));
  EXPECT_TRUE(IsDetour(req, 15, o));
  EXPECT_FALSE(IsDetour(req, 1000, PlanLatticeOptions()));  // off by default
  PlanLatticeOptions tight;
  tight.detour_ratio = 1.0;
  tight.detour_extra_cells = 0;
  EXPECT_FALSE(IsDetour(req, 10, tight));
  EXPECT_TRUE(IsDetour(req, 11, tight));
}

// A successful first path judged a detour is decoded again by the retry decoder, and the plan is
// the shorter of the two successful paths (options that judge every path a detour, so that the
// shipped model's open reach exercises it; each decoder also run alone for the reference).
TEST(PlanLattice, DetourRetryKeepsTheShorterSuccessfulPath) {
  testing::ShippedOpenReach reach;
  ASSERT_NO_FATAL_FAILURE(testing::LoadShippedOpenReach(&reach));
  OnnxPolicy* policy = reach.policy.get();
  const LatticeSpec L = policy->info().lattice;
  const DecodeRequest& req = reach.request;
  LatticeDecoder::Config gc;
  gc.mode = LatticeDecoder::Mode::kGreedy;
  LatticeDecoder greedy(policy, gc);
  LatticeDecoder retry(policy, RetryBeamConfig(5));
  AStarPlanner astar(L);
  DecodeResult g, b;
  ASSERT_TRUE(greedy.Decode(req, &g).ok());
  ASSERT_TRUE(retry.Decode(req, &b).ok());
  ASSERT_TRUE(IsSuccessfulPath(req.start, g.path, req.waypoints, &reach.free, L));
  const bool beam_ok = IsSuccessfulPath(req.start, b.path, req.waypoints, &reach.free, L);

  PlanLatticeOptions always;
  always.detour_ratio = 0.5;
  always.detour_extra_cells = 0;
  PlanResult r;
  ASSERT_TRUE(PlanLattice(&greedy, &astar, req, &r, &retry, always).ok());
  EXPECT_TRUE(r.detour_retry);
  EXPECT_FALSE(r.used_retry);  // the first decode did not fail
  EXPECT_TRUE(r.model_success);
  EXPECT_FALSE(r.used_fallback);
  EXPECT_EQ(r.decode.path, g.path);
  EXPECT_EQ(r.retry_decode.path, b.path);
  const bool keep_beam = beam_ok && b.path.size() < g.path.size();
  EXPECT_EQ(r.detour_retry_kept, keep_beam);
  EXPECT_EQ(r.path, keep_beam ? b.path : g.path);

  PlanLatticeOptions measured;  // 1.2 x L1 + 2: this open reach is no detour, the retry does not run
  measured.detour_ratio = 1.2;
  PlanResult n;
  ASSERT_TRUE(PlanLattice(&greedy, &astar, req, &n, &retry, measured).ok());
  ASSERT_FALSE(IsDetour(req, g.path.size(), measured));
  EXPECT_FALSE(n.detour_retry);
  EXPECT_TRUE(n.retry_decode.path.empty());
  EXPECT_EQ(n.path, g.path);
}

// The detour retry keeps the beam's shorter path: a generated pick-and-place
// (tests/data/golden_detour.json, `python -m pathformer.golden --model models/pathformer.onnx
// --out tests/data/golden_detour.json --detour-case`) whose greedy path succeeds with 80 cells
// for an L1 length of 64 through its waypoints, and whose beam path succeeds with fewer.
TEST(PlanLattice, DetourRetryReplacesAGreedyDetourByTheShorterBeamPath) {
  auto g = std::make_unique<testing::GoldenTiny>();
  ASSERT_TRUE(testing::LoadGolden("golden_detour.json", g.get()));
  std::unique_ptr<OnnxPolicy> policy;
  ASSERT_NO_FATAL_FAILURE(testing::LoadShippedPolicy(&policy));
  const LatticeSpec L = policy->info().lattice;
  const DecodeRequest& req = g->cases[0].request;
  LatticeDecoder greedy(policy.get(), RuntimeDecoderConfig(LatticeDecoder::Mode::kGreedy));
  LatticeDecoder retry(policy.get(), RetryBeamConfig(5));
  AStarPlanner astar(L);
  PlanLatticeOptions measured;
  measured.detour_ratio = 1.2;
  PlanResult r;
  ASSERT_TRUE(PlanLattice(&greedy, &astar, req, &r, &retry, measured).ok());
  EXPECT_EQ(r.decode.path, g->cases[0].greedy_path);  // = the Python greedy decoder's
  ASSERT_TRUE(IsSuccessfulPath(req.start, r.decode.path, req.waypoints, req.free, L));
  ASSERT_TRUE(IsDetour(req, r.decode.path.size(), measured));
  EXPECT_TRUE(r.detour_retry);
  EXPECT_FALSE(r.used_retry);
  EXPECT_TRUE(r.detour_retry_kept);
  EXPECT_TRUE(r.model_success);
  EXPECT_FALSE(r.used_fallback);
  EXPECT_EQ(r.path, r.retry_decode.path);
  EXPECT_LT(r.path.size(), r.decode.path.size());
  EXPECT_TRUE(IsSuccessfulPath(req.start, r.path, req.waypoints, req.free, L));
  std::printf("detour case: L1 %d, greedy %zu cells, plan %zu cells (beam)\n", WaypointL1Cells(req),
              r.decode.path.size(), r.path.size());
  PlanResult o;  // the default options (off): the detour is the plan
  ASSERT_TRUE(PlanLattice(&greedy, &astar, req, &o, &retry).ok());
  EXPECT_FALSE(o.detour_retry);
  EXPECT_EQ(o.path, o.decode.path);
}

// The wide beam on the shipped model: the speculative decode returns the paths of the one-token
// beam with the same width and pruning (seeded cluttered requests and the open reach), every one
// a successful path, in fewer policy calls; it is the head's value (no rollouts), stops at a dead
// end and needs a policy whose rows hold its width.
TEST(WideBeam, SpeculativeEqualsItsOneTokenReference) {
  OnnxPolicy::Config pc;
  pc.max_batch = kWideBeamWidth;
  std::unique_ptr<OnnxPolicy> policy;
  const EmbeddedBytes bytes = EmbeddedModelBytes();
  ASSERT_TRUE(OnnxPolicy::LoadFromBytes(bytes.data, bytes.size, pc, &policy).ok());
  const LatticeDecoder::Config c = WideBeamConfig();
  EXPECT_EQ(c.beam, kWideBeamWidth);
  EXPECT_EQ(c.beam_prune, kWideBeamPruneNats);
  EXPECT_EQ(c.beam_draft_tokens, kWideBeamDraftTokens);
  EXPECT_GT(c.beam_speculative_draft, 0);
  EXPECT_EQ(c.rollout, false);
  EXPECT_TRUE(c.stop_at_dead_end);
  LatticeDecoder wide(policy.get(), c);
  EXPECT_FALSE(wide.rollout());
  EXPECT_GT(wide.value_weight(), 0.0);
  LatticeDecoder::Config rc = c;
  rc.beam_speculative_draft = 0;
  LatticeDecoder reference(policy.get(), rc);

  const LatticeSpec L = policy->info().lattice;
  std::vector<std::unique_ptr<testing::SeededRequest>> seeded;
  std::vector<DecodeRequest> requests;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    seeded.push_back(std::make_unique<testing::SeededRequest>());
    testing::MakeSeededRequest(L, seed, seeded.back().get());
    requests.push_back(seeded.back()->request);
  }
  std::vector<std::uint8_t> open(L.num_cells(), 1);
  DecodeRequest reach;
  reach.free = &open;
  reach.start = {12, -8, 12};
  reach.waypoints = {{10, 10, 3}};
  reach.phases = {PhaseId("reach")};
  reach.task = TaskId("reach");
  requests.push_back(reach);
  long ref_calls = 0, wide_calls = 0;
  for (std::size_t i = 0; i < requests.size(); ++i) {
    SCOPED_TRACE("request " + std::to_string(i));
    DecodeResult r, w;
    ASSERT_TRUE(reference.Decode(requests[i], &r).ok());
    ASSERT_TRUE(wide.Decode(requests[i], &w).ok());
    EXPECT_EQ(w.path, r.path);
    EXPECT_EQ(w.terminated, r.terminated);
    EXPECT_TRUE(IsSuccessfulPath(requests[i].start, w.path, requests[i].waypoints, requests[i].free, L));
    ref_calls += r.steps;
    wide_calls += w.steps;
  }
  EXPECT_LT(2 * wide_calls, ref_calls);

  OnnxPolicy::Config narrow;
  narrow.max_batch = kWideBeamWidth - 1;
  std::unique_ptr<OnnxPolicy> small;
  ASSERT_TRUE(OnnxPolicy::LoadFromBytes(bytes.data, bytes.size, narrow, &small).ok());
  LatticeDecoder too_wide(small.get(), c);
  DecodeResult res;
  EXPECT_FALSE(too_wide.Decode(reach, &res).ok());
}

}  // namespace
}  // namespace pathformer
