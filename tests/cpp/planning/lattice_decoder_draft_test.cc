// LatticeDecoder drafting: speculative greedy and beam decode the golden paths in no more policy
// calls; on the shipped model straight runs and turns are verified in one call.
#include "pathformer/planning/lattice_decoder.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lattice_decoder_fixture.h"

namespace pathformer {
namespace {

using testing::GoldenTiny;
using testing::LatticeDecoderTest;
using testing::Str;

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
// beam_adaptive_draft's shorter ones alike, and with the tokens per call capped
// (beam_draft_tokens: fewer drafted moves per row when the beam has many rows).
TEST_F(LatticeDecoderTest, SpeculativeBeamEqualsBeam) {
  LatticeDecoder plain(policy_.get(), Cfg(LatticeDecoder::Mode::kBeam));
  for (int draft : {1, 4, 15}) {
    for (bool adaptive : {false, true}) {
      for (int cap : {0, 6}) {
        LatticeDecoder::Config c = Cfg(LatticeDecoder::Mode::kBeam);
        c.beam_speculative_draft = draft;
        c.beam_adaptive_draft = adaptive;
        c.beam_draft_tokens = cap;
        LatticeDecoder spec(policy_.get(), c);
        ExpectGoldenPaths(*golden_, *policy_, &plain, &spec, /*beam=*/true,
                          "draft " + std::to_string(draft) + (adaptive ? " adaptive" : " full") +
                              " cap " + std::to_string(cap));
      }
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

}  // namespace
}  // namespace pathformer
