// LatticeDecoder drafted rollouts (Config::rollout_speculative_draft, the default): the rollout
// beam with its rollouts verified many moves per call, alone or as rows of shared calls, returns
// the paths of the reference (one rollout move per call) on seeded cluttered requests and the
// golden leg_best cases, in fewer policy calls.
#include "pathformer/planning/lattice_decoder.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "lattice_decoder_fixture.h"
#include "pathformer/policy/embedded_model.h"

namespace pathformer {
namespace {

using testing::GoldenTiny;
using testing::ShippedBeamConfig;
using testing::Str;

// A seeded request on the shipped model's lattice: every cell free but a few random boxes, a
// start and 1-2 waypoints on free cells 12-40 moves apart (L1).
struct SeededRequest {
  std::vector<std::uint8_t> free;
  DecodeRequest request;
};

void MakeSeededRequest(const LatticeSpec& L, unsigned seed, SeededRequest* out) {
  std::mt19937 rng(seed);
  auto uni = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  out->free.assign(L.num_cells(), 1);
  const int boxes = uni(2, 6);
  for (int b = 0; b < boxes; ++b) {
    const Cell c0{L.x_min + uni(0, L.sx() - 6), L.y_min + uni(0, L.sy() - 6), L.z_min + uni(0, L.sz() - 6)};
    const int w = uni(2, 5), d = uni(2, 5), h = uni(2, 5);
    for (int x = 0; x < w; ++x)
      for (int y = 0; y < d; ++y)
        for (int z = 0; z < h; ++z) {
          const Cell c{c0[0] + x, c0[1] + y, c0[2] + z};
          if (L.in_bounds(c)) out->free[L.flat(c)] = 0;
        }
  }
  auto free_cell = [&]() {
    for (;;) {
      const Cell c{L.x_min + uni(2, L.sx() - 3), L.y_min + uni(2, L.sy() - 3), L.z_min + uni(2, L.sz() - 3)};
      if (out->free[L.flat(c)]) return c;
    }
  };
  DecodeRequest& r = out->request;
  r = DecodeRequest();
  r.free = &out->free;
  r.start = free_cell();
  const int n_wp = uni(1, 2);
  Cell prev = r.start;
  while (static_cast<int>(r.waypoints.size()) < n_wp) {
    const Cell c = free_cell();
    const int l1 = std::abs(c[0] - prev[0]) + std::abs(c[1] - prev[1]) + std::abs(c[2] - prev[2]);
    if (l1 < 12 || l1 > 40) continue;
    r.waypoints.push_back(c);
    prev = c;
  }
  r.phases.assign(r.waypoints.size(), PhaseId("reach"));
  if (n_wp == 2) r.phases[1] = PhaseId("descend");
  r.task = TaskId(n_wp == 2 ? "pick" : "reach");
}

TEST(DraftedRollouts, SamePathsAsOneMovePerCall) {
  // Room for both passes of every hypothesis in one call.
  OnnxPolicy::Config pc;
  pc.max_batch = 10;
  std::unique_ptr<OnnxPolicy> policy;
  const EmbeddedBytes bytes = EmbeddedModelBytes();
  ASSERT_TRUE(OnnxPolicy::LoadFromBytes(bytes.data, bytes.size, pc, &policy).ok());
  ASSERT_TRUE(policy->info().decode.rollout);
  LatticeDecoder::Config c = ShippedBeamConfig(policy->info().t_max);
  EXPECT_GT(c.rollout_speculative_draft, 0);  // the default is drafted
  c.rollout_speculative_draft = 0;
  LatticeDecoder reference(policy.get(), c);
  c.rollout_speculative_draft = LatticeDecoder::Config().rollout_speculative_draft;
  c.rollout_draft_rows = 1;
  LatticeDecoder alone(policy.get(), c);
  c.rollout_draft_rows = 10;
  LatticeDecoder shared(policy.get(), c);

  std::vector<DecodeRequest> requests;
  std::vector<std::unique_ptr<SeededRequest>> seeded;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    seeded.push_back(std::make_unique<SeededRequest>());
    MakeSeededRequest(policy->info().lattice, seed, seeded.back().get());
    requests.push_back(seeded.back()->request);
  }
  std::vector<std::unique_ptr<GoldenTiny>> goldens;
  for (const char* name : {"golden_leg_best.json", "golden_leg_restart.json"}) {
    goldens.push_back(std::make_unique<GoldenTiny>());
    ASSERT_TRUE(testing::LoadGolden(name, goldens.back().get())) << name;
    for (const auto& gc : goldens.back()->cases) requests.push_back(gc.request);
  }
  long ref_calls = 0, alone_calls = 0, shared_calls = 0;
  int restarts = 0;
  for (std::size_t i = 0; i < requests.size(); ++i) {
    SCOPED_TRACE("request " + std::to_string(i));
    DecodeResult r, a, s;
    ASSERT_TRUE(reference.Decode(requests[i], &r).ok());
    ASSERT_TRUE(alone.Decode(requests[i], &a).ok());
    ASSERT_TRUE(shared.Decode(requests[i], &s).ok());
    EXPECT_FALSE(r.path.empty());
    EXPECT_EQ(a.path, r.path) << "reference " << Str(r.path) << "\n drafted " << Str(a.path);
    EXPECT_EQ(s.path, r.path) << "reference " << Str(r.path) << "\n shared " << Str(s.path);
    EXPECT_EQ(a.terminated, r.terminated);
    EXPECT_EQ(s.terminated, r.terminated);
    EXPECT_EQ(a.leg_restarts, r.leg_restarts);
    EXPECT_EQ(s.leg_restarts, r.leg_restarts);
    ref_calls += r.steps;
    alone_calls += a.steps;
    shared_calls += s.steps;
    restarts += r.leg_restarts;
  }
  EXPECT_GT(restarts, 0);  // the restart case re-feeds a completion on both sides
  EXPECT_LT(2 * alone_calls, ref_calls);
  EXPECT_LT(shared_calls, alone_calls);
}

}  // namespace
}  // namespace pathformer
