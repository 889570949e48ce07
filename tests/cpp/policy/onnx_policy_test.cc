#include "pathformer/policy/onnx_policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <fstream>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "golden_tiny.h"
#include "pathformer/planning/lattice_decoder.h"
#include "pathformer/policy/embedded_model.h"

namespace pathformer {
namespace {

using testing::GoldenTiny;
using testing::LoadGolden;
using testing::TinyModelPath;

std::unique_ptr<OnnxPolicy> LoadTiny(OnnxPolicy::Config config = {}) {
  std::unique_ptr<OnnxPolicy> p;
  Status s = OnnxPolicy::LoadFromFile(TinyModelPath(), config, &p);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return p;
}

const GoldenTiny& Golden() {
  static const auto* g = [] {
    auto* out = new GoldenTiny();
    EXPECT_TRUE(testing::LoadGoldenTiny(out));
    return out;
  }();
  return *g;
}

std::string WriteTemp(const std::string& name, const std::string& bytes) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// --- a minimal valid ONNX model (y = Identity(x)) encoded by hand: a graph that is not ours ---
std::string Varint(std::uint64_t v) {
  std::string s;
  do {
    std::uint8_t b = v & 0x7f;
    v >>= 7;
    s.push_back(static_cast<char>(b | (v ? 0x80 : 0)));
  } while (v);
  return s;
}
std::string Field(int field, const std::string& bytes) {  // length-delimited
  return Varint((field << 3) | 2) + Varint(bytes.size()) + bytes;
}
std::string FieldInt(int field, std::uint64_t v) { return Varint(field << 3) + Varint(v); }

std::string IdentityModel() {
  const std::string dim = Field(1, FieldInt(1, 1));                 // Dimension{dim_value 1}
  const std::string type = Field(1, FieldInt(1, 1) + Field(2, dim));  // Tensor{float, shape}
  auto value_info = [&](const std::string& name) { return Field(1, name) + Field(2, type); };
  const std::string node = Field(1, "x") + Field(2, "y") + Field(3, "id") + Field(4, "Identity");
  const std::string graph = Field(1, node) + Field(2, "g") + Field(11, value_info("x")) +
                            Field(12, value_info("y"));
  return FieldInt(1, 8) + Field(8, Field(1, "") + FieldInt(2, 17)) + Field(7, graph);
}

TEST(OnnxPolicy, LoadsTinyModelMetadata) {
  auto p = LoadTiny();
  ASSERT_TRUE(p);
  const PolicyModelInfo& mi = p->info();
  EXPECT_EQ(mi.format, "pathformer-step-v1");
  EXPECT_TRUE(mi.lattice == DefaultLatticeSpec());
  EXPECT_EQ(mi.n_layers, 1);
  EXPECT_EQ(mi.n_heads, 2);
  EXPECT_EQ(mi.head_dim, 16);
  EXPECT_EQ(mi.n_prefix, 81);
  EXPECT_EQ(mi.t_max, 256);
  EXPECT_EQ(mi.decode.beam, 5);
  EXPECT_DOUBLE_EQ(mi.decode.beta, 5.0);
  EXPECT_FALSE(mi.remaining_to_subgoal);  // exported before model_config.value_target
  EXPECT_EQ(p->max_steps(), 256);
}

TEST(OnnxPolicy, EmbeddedModelLoads) {
  const EmbeddedBytes b = EmbeddedModelBytes();
  ASSERT_NE(b.data, nullptr);
  ASSERT_GT(b.size, 1000u);
  std::ifstream in(EmbeddedModelSource(), std::ios::binary);
  ASSERT_TRUE(in) << EmbeddedModelSource();
  std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(file.size(), b.size) << "embedded bytes differ from " << EmbeddedModelSource();
  EXPECT_EQ(0, std::memcmp(file.data(), b.data, b.size));
  std::unique_ptr<OnnxPolicy> p;
  Status s = OnnxPolicy::LoadFromBytes(b.data, b.size, {}, &p);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(p->info().format, "pathformer-step-v1");
  // the shipped model's remaining head counts the steps to the current sub-goal
  EXPECT_TRUE(p->info().has_remaining);
  EXPECT_TRUE(p->info().remaining_to_subgoal);
}

// The shipped file's decode metadata carries "dominance": false, a rule the decoder no longer has:
// it loads as it is (above), and the same file asking for the rule is refused, not decoded without it.
TEST(OnnxPolicy, RetiredDominanceRuleMustBeOff) {
  const EmbeddedBytes b = EmbeddedModelBytes();
  std::string bytes(reinterpret_cast<const char*>(b.data), b.size);
  const std::string off = "\"dominance\": false", on = "\"dominance\": true ";  // same length
  std::size_t at = bytes.find(off);
  ASSERT_NE(at, std::string::npos) << "the shipped metadata no longer carries the key";
  for (; at != std::string::npos; at = bytes.find(off, at)) bytes.replace(at, off.size(), on);
  std::unique_ptr<OnnxPolicy> p;
  Status s = OnnxPolicy::LoadFromBytes(bytes.data(), bytes.size(), {}, &p);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
  EXPECT_NE(s.message().find("dominance"), std::string::npos) << s.message();
  EXPECT_FALSE(p);
}

TEST(OnnxPolicy, MissingFileIsNotFound) {
  std::unique_ptr<OnnxPolicy> p;
  Status s = OnnxPolicy::LoadFromFile("/nonexistent/model.onnx", {}, &p);
  EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.ToString();
  EXPECT_FALSE(p);
}

TEST(OnnxPolicy, CorruptFileIsInvalidArgument) {
  std::ifstream in(TinyModelPath(), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000u);
  std::unique_ptr<OnnxPolicy> p;
  Status s = OnnxPolicy::LoadFromFile(WriteTemp("truncated.onnx", bytes.substr(0, bytes.size() / 3)),
                                      {}, &p);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  s = OnnxPolicy::LoadFromFile(WriteTemp("garbage.onnx", "this is not a protobuf at all"), {}, &p);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  s = OnnxPolicy::LoadFromFile(WriteTemp("empty.onnx", ""), {}, &p);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_FALSE(p);
}

TEST(OnnxPolicy, ForeignOnnxModelIsRefused) {
  const std::string bytes = IdentityModel();
  std::unique_ptr<OnnxPolicy> p;
  Status s = OnnxPolicy::LoadFromBytes(bytes.data(), bytes.size(), {}, &p);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
  EXPECT_NE(s.message().find("PathFormer step graph"), std::string::npos) << s.message();
  EXPECT_FALSE(p);
}

TEST(OnnxPolicy, ModelFromAnotherLatticeIsRefused) {
  OnnxPolicy::Config config;
  LatticeSpec other = DefaultLatticeSpec();
  other.z_max = 30;
  config.expected_lattice = other;
  std::unique_ptr<OnnxPolicy> p;
  Status s = OnnxPolicy::LoadFromFile(TinyModelPath(), config, &p);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
  EXPECT_NE(s.message().find("lattice"), std::string::npos) << s.message();
  other = DefaultLatticeSpec();
  other.resolution_m = 0.025;
  config.expected_lattice = other;
  s = OnnxPolicy::LoadFromFile(TinyModelPath(), config, &p);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
}

// Feeds the first `steps` states of a golden case's greedy path, one Step() each; `check(t,
// logits, remaining)` sees the outputs (remaining only when `with_remaining`).
template <typename Check>
void WalkGoldenGreedy(OnnxPolicy* p, const GoldenTiny& g, const testing::GoldenCase& gc,
                      std::size_t steps, bool with_remaining, Check check) {
  const DecodeRequest& req = gc.request;
  ASSERT_TRUE(p->BeginEpisode(g.free.data(), g.free.size()).ok());
  StepFeatures f;
  f.cell = req.start;
  int wp = AdvanceGoal(req.start, 0, req.waypoints);
  const int last = static_cast<int>(req.waypoints.size()) - 1;
  f.task = req.task;
  f.prev_move = kTerminal;
  for (std::size_t t = 0; t < steps; ++t) {
    f.goal = req.waypoints[wp];
    f.phase = req.phases[wp];
    f.final = wp == last;
    f.t = static_cast<int>(t);
    float logits[kNumLogits];
    float remaining = 0.0f;
    Status s = p->Step(&f, 1, logits, with_remaining ? &remaining : nullptr);
    ASSERT_TRUE(s.ok()) << s.ToString();
    check(t, logits, remaining);
    // follow the golden greedy path
    const Cell next = gc.greedy_path[t];
    for (int m = 0; m < kNumMoves; ++m) {
      if (Cell{f.cell[0] + kMoves[m][0], f.cell[1] + kMoves[m][1], f.cell[2] + kMoves[m][2]} == next) {
        f.prev_move = m;
      }
    }
    f.cell = next;
    wp = AdvanceGoal(next, wp, req.waypoints);
  }
}

TEST(OnnxPolicy, FirstStepsMatchGoldenLogits) {
  auto p = LoadTiny();
  ASSERT_TRUE(p);
  const GoldenTiny& g = Golden();
  ASSERT_FALSE(g.cases.empty());
  double worst = 0.0;
  for (const auto& gc : g.cases) {
    WalkGoldenGreedy(p.get(), g, gc, gc.greedy_logits.size(), false,
                     [&](std::size_t t, const float* logits, float) {
                       for (int a = 0; a < kNumLogits; ++a) {
                         EXPECT_NEAR(logits[a], gc.greedy_logits[t][a], 1e-4) << "step " << t << " action " << a;
                         worst = std::max(worst, std::abs(logits[a] - gc.greedy_logits[t][a]));
                       }
                     });
    EXPECT_EQ(p->cache_len(), p->info().n_prefix + static_cast<int>(gc.greedy_logits.size()));
  }
  std::printf("max |logit - golden| over %zu cases: %.3g\n", g.cases.size(), worst);
}

// The session options (graph optimisation level, arena, memory pattern) change how ORT runs the
// graph, not what it computes: every variant gives Python's golden logits; an unknown level is
// refused at load.
TEST(OnnxPolicy, SessionOptionsKeepTheLogits) {
  const GoldenTiny& g = Golden();
  ASSERT_FALSE(g.cases.empty());
  for (const auto& [level, arena, pattern] : {std::tuple{0, true, true}, {1, true, true}, {2, true, true},
                                              {99, false, true}, {99, true, false}}) {
    OnnxPolicy::Config c;
    c.graph_optimization_level = level;
    c.cpu_mem_arena = arena;
    c.mem_pattern = pattern;
    auto p = LoadTiny(c);
    ASSERT_TRUE(p);
    const auto& gc = g.cases.front();
    WalkGoldenGreedy(p.get(), g, gc, gc.greedy_logits.size(), false,
                     [&](std::size_t t, const float* logits, float) {
                       for (int a = 0; a < kNumLogits; ++a) {
                         EXPECT_NEAR(logits[a], gc.greedy_logits[t][a], 1e-4) << "level " << level << " step " << t;
                       }
                     });
  }
  OnnxPolicy::Config bad;
  bad.graph_optimization_level = 3;
  std::unique_ptr<OnnxPolicy> p;
  Status s = OnnxPolicy::LoadFromFile(TinyModelPath(), bad, &p);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("graph_optimization_level"), std::string::npos) << s.message();
}

// The shipped graph's `remaining` output (remaining-steps estimate, in steps) equals Python's
// (golden_default.json) along the golden greedy paths; the tiny graph has none and says so.
TEST(OnnxPolicy, RemainingOutputMatchesGolden) {
  const EmbeddedBytes b = EmbeddedModelBytes();
  std::unique_ptr<OnnxPolicy> p;
  ASSERT_TRUE(OnnxPolicy::LoadFromBytes(b.data, b.size, {}, &p).ok());
  ASSERT_TRUE(p->info().has_remaining);
  auto g = std::make_unique<GoldenTiny>();
  ASSERT_TRUE(LoadGolden("golden_default.json", g.get()));
  double worst = 0.0;
  int checked = 0;
  for (const auto& gc : g->cases) {
    ASSERT_EQ(gc.greedy_remaining.size(), gc.greedy_logits.size());
    WalkGoldenGreedy(p.get(), *g, gc, gc.greedy_remaining.size(), true,
                     [&](std::size_t t, const float* logits, float remaining) {
                       EXPECT_NEAR(remaining, gc.greedy_remaining[t], 1e-3) << "step " << t;
                       EXPECT_NEAR(logits[0], gc.greedy_logits[t][0], 1e-4) << "step " << t;
                       worst = std::max(worst, std::abs(remaining - gc.greedy_remaining[t]));
                       ++checked;
                     });
  }
  EXPECT_GT(checked, 0);
  std::printf("max |remaining - golden| over %d steps: %.3g steps\n", checked, worst);

  auto tiny = LoadTiny();
  ASSERT_TRUE(tiny);
  EXPECT_FALSE(tiny->info().has_remaining);
  const GoldenTiny& gt = Golden();
  ASSERT_TRUE(tiny->BeginEpisode(gt.free.data(), gt.free.size()).ok());
  StepFeatures f;
  f.cell = gt.cases[0].request.start;
  f.goal = gt.cases[0].request.waypoints[0];
  float logits[kNumLogits];
  float remaining = 0.0f;
  Status s = tiny->Step(&f, 1, logits, &remaining);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
}

// Two first-step rows of one pick: far apart on the lattice, the same goal.
void TwoFirstRows(StepFeatures rows[2]) {
  rows[0].cell = {12, -2, 8};
  rows[1].cell = {-19, 10, 2};
  for (int i = 0; i < 2; ++i) {
    rows[i].goal = {0, -10, 10};
    rows[i].phase = 1;
    rows[i].task = 1;
  }
}

// Cache rows reordered by parent index continue exactly like the parent's own rollout.
TEST(OnnxPolicy, ReorderCacheMatchesSeparateRollout) {
  auto p = LoadTiny();
  ASSERT_TRUE(p);
  const GoldenTiny& g = Golden();
  StepFeatures rows[2];
  TwoFirstRows(rows);
  auto advance = [](StepFeatures* r, int move, int t) {
    r->cell = {r->cell[0] + kMoves[move][0], r->cell[1] + kMoves[move][1], r->cell[2] + kMoves[move][2]};
    r->prev_move = move;
    r->t = t;
  };
  // Batched: two rows for two steps, then keep row 1 twice and step again.
  ASSERT_TRUE(p->BeginEpisode(g.free.data(), g.free.size()).ok());
  float lo[2 * kNumLogits];
  StepFeatures b[2] = {rows[0], rows[1]};
  ASSERT_TRUE(p->Step(b, 2, lo).ok());
  advance(&b[0], 1, 1);
  advance(&b[1], 0, 1);
  ASSERT_TRUE(p->Step(b, 2, lo).ok());
  const int parents[3] = {1, 1, 0};
  ASSERT_TRUE(p->ReorderCache(parents, 3).ok());
  StepFeatures c[3] = {b[1], b[1], b[0]};
  advance(&c[0], 3, 2);
  advance(&c[1], 3, 2);
  advance(&c[2], 4, 2);
  float batched[3 * kNumLogits];
  ASSERT_TRUE(p->Step(c, 3, batched).ok());
  // Separate: row 1 alone, then row 0 alone.
  for (int which : {1, 0}) {
    StepFeatures r = rows[which];
    ASSERT_TRUE(p->BeginEpisode(g.free.data(), g.free.size()).ok());
    float single[kNumLogits];
    ASSERT_TRUE(p->Step(&r, 1, single).ok());
    advance(&r, which == 0 ? 1 : 0, 1);
    ASSERT_TRUE(p->Step(&r, 1, single).ok());
    advance(&r, which == 0 ? 4 : 3, 2);
    ASSERT_TRUE(p->Step(&r, 1, single).ok());
    for (int a = 0; a < kNumLogits; ++a) {
      if (which == 1) {
        EXPECT_NEAR(batched[a], single[a], 1e-5);
        EXPECT_NEAR(batched[kNumLogits + a], single[a], 1e-5);
      } else {
        EXPECT_NEAR(batched[2 * kNumLogits + a], single[a], 1e-5);
      }
    }
  }
}

// N tokens in one call give the logits of N one-token calls; truncating the cache drops the
// speculative tail, and the next step continues as if it had never been fed.
TEST(OnnxPolicy, MultiTokenStepAndTruncateMatchOneTokenSteps) {
  auto p = LoadTiny();
  ASSERT_TRUE(p);
  const GoldenTiny& g = Golden();
  StepFeatures seq[5];
  for (int j = 0; j < 5; ++j) {
    seq[j].cell = {10 - j, -4, 6};
    seq[j].goal = {0, -10, 10};
    seq[j].phase = 1;
    seq[j].task = 1;
    seq[j].prev_move = j == 0 ? kTerminal : 2;
    seq[j].t = j;
  }
  float one[5 * kNumLogits];
  ASSERT_TRUE(p->BeginEpisode(g.free.data(), g.free.size()).ok());
  for (int j = 0; j < 5; ++j) ASSERT_TRUE(p->Step(&seq[j], 1, one + j * kNumLogits).ok());
  float multi[5 * kNumLogits];
  ASSERT_TRUE(p->BeginEpisode(g.free.data(), g.free.size()).ok());
  ASSERT_TRUE(p->StepTokens(seq, 1, 2, multi).ok());
  EXPECT_EQ(p->cache_len(), p->info().n_prefix + 2);
  // Feed tokens 2..4 and a wrong fifth token, then drop the wrong one.
  StepFeatures tail[4] = {seq[2], seq[3], seq[4], seq[4]};
  tail[3].cell = {-5, 5, 5};
  tail[3].t = 5;
  float scratch[4 * kNumLogits];
  ASSERT_TRUE(p->StepTokens(tail, 1, 4, scratch).ok());
  std::copy(scratch, scratch + 3 * kNumLogits, multi + 2 * kNumLogits);
  for (int i = 0; i < 5 * kNumLogits; ++i) EXPECT_NEAR(multi[i], one[i], 1e-4) << i;
  ASSERT_TRUE(p->TruncateCache(p->info().n_prefix + 4).ok());
  EXPECT_EQ(p->TruncateCache(0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(p->TruncateCache(p->cache_len() + 1).code(), StatusCode::kInvalidArgument);
  // Re-feed token 4 after truncating to 4 step tokens: same logits as the one-token rollout.
  float again[kNumLogits];
  ASSERT_TRUE(p->Step(&seq[4], 1, again).ok());
  for (int a = 0; a < kNumLogits; ++a) EXPECT_NEAR(again[a], one[4 * kNumLogits + a], 1e-4);
  const int too_many = p->config().max_tokens_per_step + 1;
  std::vector<float> big(static_cast<std::size_t>(too_many) * kNumLogits);
  std::vector<StepFeatures> many(too_many);
  EXPECT_EQ(p->StepTokens(many.data(), 1, too_many, big.data()).code(), StatusCode::kInvalidArgument);
}

// A snapshot of the cache survives anything run on the cache in between (the beam's rollouts:
// reorder to a subset, step further): restored, the next step gives the logits of a run that
// never left; a snapshot that does not fit, or one taken of an empty cache, is an error.
TEST(OnnxPolicy, SaveAndRestoreCacheUndoTheStepsBetween) {
  auto p = LoadTiny();
  ASSERT_TRUE(p);
  const GoldenTiny& g = Golden();
  StepFeatures rows[2];
  TwoFirstRows(rows);
  StepFeatures next[2] = {rows[0], rows[1]};
  for (auto& r : next) {
    r.cell[0] += 1;
    r.prev_move = 1;
    r.t = 1;
  }
  float lo[2 * kNumLogits], want[2 * kNumLogits], got[2 * kNumLogits];
  ASSERT_TRUE(p->BeginEpisode(g.free.data(), g.free.size()).ok());
  OnnxPolicy::CacheSnapshot snap;
  EXPECT_EQ(p->SaveCache(&snap).code(), StatusCode::kFailedPrecondition);  // nothing cached yet
  ASSERT_TRUE(p->Step(rows, 2, lo).ok());
  ASSERT_TRUE(p->Step(next, 2, want).ok());

  ASSERT_TRUE(p->BeginEpisode(g.free.data(), g.free.size()).ok());
  ASSERT_TRUE(p->Step(rows, 2, lo).ok());
  ASSERT_TRUE(p->SaveCache(&snap).ok());
  EXPECT_EQ(snap.batch, 2);
  EXPECT_EQ(snap.len, p->cache_len());
  const int only_second[1] = {1};
  ASSERT_TRUE(p->ReorderCache(only_second, 1).ok());
  StepFeatures detour = next[1];
  for (int t = 1; t < 4; ++t) {
    detour.t = t;
    ASSERT_TRUE(p->Step(&detour, 1, lo).ok());
    detour.cell[2] += 1;
  }
  EXPECT_EQ(p->cache_batch(), 1);
  ASSERT_TRUE(p->RestoreCache(snap).ok());
  EXPECT_EQ(p->cache_batch(), 2);
  EXPECT_EQ(p->cache_len(), snap.len);
  ASSERT_TRUE(p->Step(next, 2, got).ok());
  for (int i = 0; i < 2 * kNumLogits; ++i) EXPECT_NEAR(got[i], want[i], 1e-5) << i;
  OnnxPolicy::CacheSnapshot bad = snap;
  bad.k.pop_back();
  EXPECT_EQ(p->RestoreCache(bad).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(p->SaveCache(nullptr).code(), StatusCode::kInvalidArgument);
}

// The scene-prefix cache: a decode over the same free mask starts from the stored prefix keys and
// values and gives the logits of a fresh encoding (a policy without the cache), for one row and
// for a batch; another mask, or ClearPrefixCache(), encodes it again.
TEST(OnnxPolicy, ScenePrefixCacheGivesTheLogitsOfAFreshEncoding) {
  OnnxPolicy::Config off_cfg;
  off_cfg.cache_scene_prefix = false;
  auto fresh = LoadTiny(off_cfg);
  OnnxPolicy::Config on_cfg;
  on_cfg.max_batch = 3;
  auto cached = LoadTiny(on_cfg);
  ASSERT_TRUE(fresh && cached);
  const GoldenTiny& g = Golden();
  StepFeatures seq[4];
  for (int j = 0; j < 4; ++j) {
    seq[j].cell = {8 - j, -2, 7};
    seq[j].goal = {-2, -10, 3};
    seq[j].phase = 2;
    seq[j].task = 3;
    seq[j].prev_move = j == 0 ? kTerminal : 2;
    seq[j].t = j;
  }
  auto rollout = [&](OnnxPolicy* p, const std::vector<std::uint8_t>& free, float* out) {
    ASSERT_TRUE(p->BeginEpisode(free.data(), free.size()).ok());
    for (int j = 0; j < 4; ++j) ASSERT_TRUE(p->Step(&seq[j], 1, out + j * kNumLogits).ok());
  };
  float ref[4 * kNumLogits], got[4 * kNumLogits];
  rollout(fresh.get(), g.free, ref);
  rollout(cached.get(), g.free, got);
  EXPECT_FALSE(cached->prefix_reused());
  rollout(cached.get(), g.free, got);
  EXPECT_TRUE(cached->prefix_reused());
  EXPECT_EQ(cached->cache_len(), cached->info().n_prefix + 4);
  for (int i = 0; i < 4 * kNumLogits; ++i) EXPECT_NEAR(got[i], ref[i], 1e-5) << i;
  // A batch of three rows from the cached prefix (the beam's first steps fork from one row).
  ASSERT_TRUE(cached->BeginEpisode(g.free.data(), g.free.size()).ok());
  EXPECT_TRUE(cached->prefix_reused());
  StepFeatures rows[3] = {seq[0], seq[0], seq[0]};
  float batch[3 * kNumLogits];
  ASSERT_TRUE(cached->Step(rows, 3, batch).ok());
  for (int r = 0; r < 3; ++r)
    for (int a = 0; a < kNumLogits; ++a) EXPECT_NEAR(batch[r * kNumLogits + a], ref[a], 1e-5);
  // Another scene: encoded again, and its logits are that scene's.
  std::vector<std::uint8_t> other = g.free;
  std::size_t flipped = 0;
  for (std::size_t c = 0; c < other.size() && flipped < 400; c += 97) {
    if (other[c]) {
      other[c] = 0;
      ++flipped;
    }
  }
  rollout(fresh.get(), other, ref);
  rollout(cached.get(), other, got);
  EXPECT_FALSE(cached->prefix_reused());
  for (int i = 0; i < 4 * kNumLogits; ++i) EXPECT_NEAR(got[i], ref[i], 1e-5) << i;
  cached->ClearPrefixCache();
  rollout(cached.get(), other, got);
  EXPECT_FALSE(cached->prefix_reused());
  for (int i = 0; i < 4 * kNumLogits; ++i) EXPECT_NEAR(got[i], ref[i], 1e-5) << i;
  // The fresh policy never reuses.
  rollout(fresh.get(), other, ref);
  EXPECT_FALSE(fresh->prefix_reused());
}

// A coarse-patch graph (the shipped one) computes its coarse grid at a map's first call and is
// fed it back afterwards: the grid is kept across episodes on the same map and recomputed when
// the map changes, and the logits always equal those of a policy that has seen only that map.
// The changed cells lie beyond the 9 x 9 x 7 fine patch but inside the coarse one, so a stale
// grid would change the logits.
TEST(OnnxPolicy, CoarseGridIsComputedOncePerMap) {
  const EmbeddedBytes b = EmbeddedModelBytes();
  std::unique_ptr<OnnxPolicy> p, q;
  ASSERT_TRUE(OnnxPolicy::LoadFromBytes(b.data, b.size, {}, &p).ok());
  ASSERT_TRUE(p->info().has_coarse);
  ASSERT_GT(p->info().coarse_grid_size, 1);
  auto g = std::make_unique<GoldenTiny>();
  ASSERT_TRUE(LoadGolden("golden_default.json", g.get()));
  const LatticeSpec& lat = p->info().lattice;
  StepFeatures f;
  f.cell = g->cases[0].request.start;
  f.goal = g->cases[0].request.waypoints[0];
  f.phase = g->cases[0].request.phases[0];
  f.task = g->cases[0].request.task;
  std::vector<std::uint8_t> map_b = g->free;
  int flipped = 0;
  for (int dx = 6; dx <= 8; ++dx)
    for (int dy = -2; dy <= 2; ++dy)
      for (int dz = 0; dz <= 2; ++dz) {
        const Cell c{f.cell[0] + dx, f.cell[1] + dy, f.cell[2] + dz};
        if (!lat.in_bounds(c)) continue;
        std::uint8_t& v = map_b[static_cast<std::size_t>(lat.flat(c))];
        v = v ? 0 : 1;
        ++flipped;
      }
  ASSERT_GT(flipped, 20);
  auto first_logits = [&](OnnxPolicy* policy, const std::vector<std::uint8_t>& free, float* out) {
    ASSERT_TRUE(policy->BeginEpisode(free.data(), free.size()).ok());
    ASSERT_TRUE(policy->Step(&f, 1, out).ok());
  };
  float a_ref[kNumLogits], b_ref[kNumLogits], got[kNumLogits];
  ASSERT_TRUE(OnnxPolicy::LoadFromBytes(b.data, b.size, {}, &q).ok());
  first_logits(q.get(), g->free, a_ref);
  ASSERT_TRUE(OnnxPolicy::LoadFromBytes(b.data, b.size, {}, &q).ok());
  first_logits(q.get(), map_b, b_ref);
  float diff = 0.0f;
  for (int a = 0; a < kNumLogits; ++a) diff = std::max(diff, std::abs(a_ref[a] - b_ref[a]));
  EXPECT_GT(diff, 1e-3f) << "the two maps must differ for the model";

  EXPECT_FALSE(p->coarse_grid_held());
  first_logits(p.get(), g->free, got);
  EXPECT_TRUE(p->coarse_grid_held());
  for (int a = 0; a < kNumLogits; ++a) EXPECT_NEAR(got[a], a_ref[a], 1e-5);
  first_logits(p.get(), g->free, got);   // same map: the held grid is fed back
  EXPECT_TRUE(p->coarse_grid_held());
  for (int a = 0; a < kNumLogits; ++a) EXPECT_NEAR(got[a], a_ref[a], 1e-5);
  ASSERT_TRUE(p->BeginEpisode(map_b.data(), map_b.size()).ok());
  EXPECT_FALSE(p->coarse_grid_held());   // another map: computed again at the next call
  ASSERT_TRUE(p->Step(&f, 1, got).ok());
  EXPECT_TRUE(p->coarse_grid_held());
  for (int a = 0; a < kNumLogits; ++a) EXPECT_NEAR(got[a], b_ref[a], 1e-5);
  first_logits(p.get(), g->free, got);
  for (int a = 0; a < kNumLogits; ++a) EXPECT_NEAR(got[a], a_ref[a], 1e-5);
}

TEST(OnnxPolicy, StepArgumentErrors) {
  OnnxPolicy::Config config;
  config.max_batch = 2;
  config.max_steps = 3;
  auto p = LoadTiny(config);
  ASSERT_TRUE(p);
  const GoldenTiny& g = Golden();
  StepFeatures rows[3];
  float lo[3 * kNumLogits];
  EXPECT_EQ(p->Step(rows, 1, lo).code(), StatusCode::kFailedPrecondition);  // no episode
  EXPECT_EQ(p->BeginEpisode(g.free.data(), 10).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(p->BeginEpisode(g.free.data(), g.free.size()).ok());
  EXPECT_EQ(p->Step(rows, 3, lo).code(), StatusCode::kInvalidArgument);  // > max_batch
  EXPECT_EQ(p->Step(rows, 0, lo).code(), StatusCode::kInvalidArgument);
  int parents[1] = {0};
  EXPECT_EQ(p->ReorderCache(parents, 1).code(), StatusCode::kFailedPrecondition);  // empty cache
  ASSERT_TRUE(p->Step(rows, 1, lo).ok());
  EXPECT_EQ(p->Step(rows, 2, lo).code(), StatusCode::kInvalidArgument);  // batch != cache rows
  parents[0] = 1;
  EXPECT_EQ(p->ReorderCache(parents, 1).code(), StatusCode::kInvalidArgument);  // no row 1
  ASSERT_TRUE(p->Step(rows, 1, lo).ok());
  ASSERT_TRUE(p->Step(rows, 1, lo).ok());
  EXPECT_EQ(p->Step(rows, 1, lo).code(), StatusCode::kOutOfRange);  // cache reserved for 3 steps
}

TEST(OnnxPolicy, VocabularyIds) {
  EXPECT_EQ(PhaseId("reach"), 0);
  EXPECT_EQ(PhaseId("retreat"), 6);
  EXPECT_EQ(PhaseId("fly"), -1);
  EXPECT_EQ(TaskId("pick_place"), 3);
  EXPECT_EQ(TaskId(""), -1);
}

}  // namespace
}  // namespace pathformer
