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
#include "seeded_request.h"
#include "pathformer/policy/embedded_model.h"

namespace pathformer {
namespace {

using testing::GoldenTiny;
using testing::ShippedBeamConfig;
using testing::MakeSeededRequest;
using testing::SeededRequest;
using testing::Str;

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
