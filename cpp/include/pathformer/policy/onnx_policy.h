// The PathFormer policy: the exported step graph ("pathformer-step-v1", python_train/pathformer/
// export.py) run through ONNX Runtime with a KV cache that lives in buffers owned here.
//
// One decode = BeginEpisode(free) followed by Step() calls, one per decoding step, for B rows
// (B = 1 for greedy, <= beam width for beam search). The first Step of an episode also emits the
// model's n_prefix scene tokens; later steps attend to the cached keys/values, so a step costs
// O(cache length), not O(cache length^2). Between steps the beam search may ReorderCache() rows
// by parent index. Everything is sized at load for max_batch rows and t_max steps, so Step()
// does not grow any buffer (ORT still creates small tensor headers per call).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"

namespace pathformer {

// Vocabularies of the step graph's categorical inputs (pathformer.tasks.PHASES / TASKS).
inline constexpr std::array<const char*, 7> kPhaseNames{
    "reach", "approach", "descend", "lift", "transport", "lower", "retreat"};
inline constexpr std::array<const char*, 4> kTaskNames{"reach", "pick", "place", "pick_place"};
// Index of `name` in kPhaseNames / kTaskNames, or -1.
int PhaseId(const std::string& name);
int TaskId(const std::string& name);

// Which finished hypothesis a beam returns (pathformer.decode.DecodeConfig.select).
// kScore: the best final score. kShortest: the beam stops at the first step where a hypothesis
// finishes; of those (the shortest complete paths) the fewest changes of direction, then the move
// sequence first in the kMoves order (+z, +x, -x, +y, -y, -z: the corpus's convention).
enum class BeamSelect { kScore, kShortest };

// Decoder defaults exported with the model (pathformer.decode.DecodeConfig).
struct ModelDecodeDefaults {
  int beam = 5;
  double alpha = 0.0;
  double beta = 5.0;
  int t_max = 256;
  // Value-guided beam weight (pathformer.decode.DecodeConfig.value_weight); 0 when the metadata
  // predates it.
  double value_weight = 0.0;
  // Beam nats per change of direction (DecodeConfig.turn_penalty); 0 when the metadata predates it.
  double turn_penalty = 0.0;
  // kScore when the metadata predates it.
  BeamSelect select = BeamSelect::kScore;
  // Beam (select kShortest): one hypothesis per state (DecodeConfig.merge); false when the
  // metadata predates it.
  bool merge = false;
  // Beam (select kShortest): each leg stops at its first finish (DecodeConfig.leg_stop); false
  // when the metadata predates it.
  bool leg_stop = false;
  // Beam (with leg_stop): a closed set per leg (DecodeConfig.closed); false when the metadata
  // predates it.
  bool closed = false;
  // Value-guided beam: the value of each live hypothesis is the cost of the policy's own greedy
  // rollout to its sub-goal (DecodeConfig.rollout), its argmax charged rollout_tau logits per
  // change of direction, its cost rollout_turn_cost steps per change; false / 0 / 0 when the
  // metadata predates it.
  bool rollout = false;
  double rollout_tau = 0.0;
  int rollout_width = 1;  // rollouts per state (DecodeConfig.rollout_width); 1 before the option
  double rollout_turn_cost = 0.0;
  // Rollout beam with leg_stop: a leg's best rollout completion replaces the beam when it beats
  // every finisher (DecodeConfig.leg_best); false when the metadata predates it.
  bool leg_best = false;
  // A rollout gives up after rollout_slack_factor * L1 + rollout_slack_moves moves
  // (DecodeConfig.rollout_slack, needed in the metadata when rollout is set).
  int rollout_slack_factor = 0;
  int rollout_slack_moves = 0;
};

// What the model metadata says about the graph.
struct PolicyModelInfo {
  LatticeSpec lattice;
  int n_layers = 0;
  int n_heads = 0;
  int d_model = 0;
  int head_dim = 0;     // d_model / n_heads
  int n_prefix = 0;     // scene prefix tokens emitted by the first step of a decode
  int t_max = 0;        // longest trajectory (steps) the model was built for
  ModelDecodeDefaults decode;
  bool has_remaining = false;  // the graph outputs "remaining" (remaining-steps estimate, [B, N])
  // model_config.value_target == "subgoal": `remaining` counts the steps to the token's current
  // sub-goal (plus model_config.value_turn_cost steps per turn the expert makes on the rest of the
  // leg, for models trained with it: the same unit, so the decoder needs nothing else), and the
  // value-guided beam adds the later legs' L1 lengths (LatticeDecoder);
  // false ("total", or metadata before the field): the steps to the end of the task.
  bool remaining_to_subgoal = false;
  // The graph has the coarse-grid input/output pair (coarse_in / coarse_out, a model with a
  // coarse occupancy patch); coarse_grid_size = C_grid, the floats of coarse_out.
  bool has_coarse = false;
  int coarse_grid_size = 0;
  std::string format;
  std::string pathformer_version;
  std::string urdf_sha256;
  std::string task_config_json;  // "task_config": the task-waypoint rule (tasks/task_builder.h)
};

// Inputs of one step token (one row of the batch). Cells in lattice coordinates.
struct StepFeatures {
  Cell cell{};          // current TCP cell
  Cell goal{};          // current sub-goal (waypoint being executed)
  int phase = 0;        // index in kPhaseNames of the sub-goal's phase
  int task = 0;         // index in kTaskNames
  bool final = false;   // the sub-goal is the task's last waypoint
  int prev_move = kTerminal;  // previous move 0..5, or 6 (= kTerminal) at the first step
  int t = 0;            // step index
};

inline constexpr int kNumLogits = kNumMoves + 1;  // 6 moves + TERMINAL

class OnnxPolicy {
 public:
  struct Config {
    int intra_op_threads = 1;  // ORT intra-op threads (the runtime decodes one request per core)
    int max_batch = 5;         // rows reserved for the KV cache (the beam width)
    int max_steps = 0;         // steps reserved for the KV cache; 0 = the model's t_max
    // Tokens one StepTokens() call may feed per row (speculative greedy decoding verifies a
    // drafted run of moves in one call). The cache still holds at most max_steps step tokens.
    // 17 = the current token + LatticeDecoder::Config's default draft of 16 moves.
    int max_tokens_per_step = 17;
    // Keep the scene prefix's keys/values of the last scene: a decode over the same free mask
    // (the map did not change since the last plan: re-plans, queued tasks, beam after greedy)
    // starts from them instead of encoding the 81 prefix tokens again (~2.4 ms of ~7). The
    // prefix depends on the free mask only (the graph's prefix tokens see no step input).
    bool cache_scene_prefix = true;
    // ONNX Runtime session options (pathformer_bench's ort_options section times each on the
    // shipped graph): graph optimisation level 0 = none, 1 = basic, 2 = extended, 99 = all; the
    // CPU arena allocator and the memory-pattern planner (ORT's defaults: on).
    int graph_optimization_level = 99;
    bool cpu_mem_arena = true;
    bool mem_pattern = true;
    // Lattice the model must have been trained on; unset = DefaultLatticeSpec().
    std::optional<LatticeSpec> expected_lattice;
  };

  static Status LoadFromFile(const std::string& path, const Config& config,
                             std::unique_ptr<OnnxPolicy>* policy);
  // `data` is copied by ORT during the call; it need not outlive it.
  static Status LoadFromBytes(const void* data, std::size_t size, const Config& config,
                              std::unique_ptr<OnnxPolicy>* policy);

  ~OnnxPolicy();
  OnnxPolicy(const OnnxPolicy&) = delete;
  OnnxPolicy& operator=(const OnnxPolicy&) = delete;

  const PolicyModelInfo& info() const { return info_; }
  const Config& config() const { return config_; }
  int max_batch() const { return config_.max_batch; }
  int max_steps() const { return max_steps_; }

  // Starts a decode over a scene. free: lattice.num_cells() bytes, 1 = free cell, flat lattice
  // order. Clears the KV cache.
  Status BeginEpisode(const std::uint8_t* free, std::size_t num_cells);

  // One decoding step for `batch` rows. On the first step of an episode any batch in
  // [1, max_batch] is accepted; afterwards `batch` must equal cache_batch(). logits_out gets
  // batch * kNumLogits raw logits (row-major [B, 7]).
  Status Step(const StepFeatures* rows, int batch, float* logits_out,
              float* remaining_out = nullptr) {
    return StepTokens(rows, batch, 1, logits_out, remaining_out);
  }

  // `n_tokens` consecutive step tokens per row in one call (causal among themselves; the graph
  // has a dynamic token axis). tokens: row-major [batch][n_tokens]; logits_out gets
  // batch * n_tokens * kNumLogits raw logits, [B, N, 7]. The cache grows by n_tokens (plus the
  // scene prefix on the first call); TruncateCache drops tokens that were fed speculatively.
  // remaining_out (optional, only for a graph with info().has_remaining) gets batch * n_tokens
  // remaining-steps estimates [B, N], in steps.
  Status StepTokens(const StepFeatures* tokens, int batch, int n_tokens, float* logits_out,
                    float* remaining_out = nullptr);

  // Keeps the first `len` cached tokens of every row (len in [1, cache_len()]).
  Status TruncateCache(int len);

  // Keeps cache row parents[i] as new row i, i < new_batch (rows may repeat: a beam forking).
  Status ReorderCache(const int* parents, int new_batch);

  // A copy of the KV cache (rows, tokens and values): the beam's rollouts run further steps on
  // some of its rows and then put the beam's cache back. Buffers grow to the largest cache seen.
  struct CacheSnapshot {
    std::vector<float> k, v;
    int len = 0;
    int batch = 0;
  };
  Status SaveCache(CacheSnapshot* out) const;
  Status RestoreCache(const CacheSnapshot& in);

  // Forgets the cached scene prefix (the next decode encodes it again).
  void ClearPrefixCache() { prefix_valid_ = false; }
  // The current episode started from the cached scene prefix.
  bool prefix_reused() const { return prefix_hit_; }
  // A coarse-patch graph: the coarse grid of the current free mask is held (computed by an
  // earlier call on this map), so calls feed it instead of recomputing it.
  bool coarse_grid_held() const { return coarse_valid_; }

  // Step tokens fed since the policy was loaded (batch x tokens per call, padding included;
  // the scene prefix not counted): with the call count, what a decoder costs.
  std::int64_t tokens_fed() const { return tokens_fed_; }
  int cache_len() const { return cache_len_; }      // cached tokens per row (prefix + steps)
  int cache_batch() const { return cache_batch_; }  // rows in the cache

 private:
  struct OrtState;
  OnnxPolicy() = default;
  static Status Create(const void* data, std::size_t size, const std::string* path,
                       const Config& config, std::unique_ptr<OnnxPolicy>* policy);
  Status ReadMetadata(const LatticeSpec& expected);
  std::size_t RowStride() const;  // floats of one (layer, row) block at the current length

  Config config_;
  PolicyModelInfo info_;
  std::unique_ptr<OrtState> ort_;
  int max_steps_ = 0;
  int max_tokens_ = 0;  // n_prefix + max_steps
  bool episode_open_ = false;
  int cache_len_ = 0;
  int cache_batch_ = 0;
  std::int64_t tokens_fed_ = 0;
  // KV cache ping-pong: kv_[cur_] holds the cache [L, B, H, cache_len, dh] (contiguous prefix),
  // the step writes present into kv_[1 - cur_] and then flips cur_.
  std::array<std::vector<float>, 2> k_, v_;
  int cur_ = 0;
  std::vector<std::uint8_t> free_;
  std::vector<std::int64_t> cell_, goal_, phase_, task_, final_, prev_, t_;
  std::vector<float> logits_;
  std::vector<float> remaining_;
  std::int64_t n_prefix_feed_ = 0;
  // Scene-prefix cache: the free mask it was computed for and its keys/values, [L, H, n_prefix, dh].
  std::vector<std::uint8_t> prefix_free_;
  std::vector<float> prefix_k_, prefix_v_;
  bool prefix_valid_ = false;
  bool prefix_hit_ = false;
  // Coarse grid [C_grid] of free_ (valid once a call on this map returned it).
  std::vector<float> coarse_;
  bool coarse_valid_ = false;
};

}  // namespace pathformer
