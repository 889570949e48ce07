#include "pathformer/policy/onnx_policy.h"

#include "pathformer/policy/model_metadata.h"

#include <onnxruntime_cxx_api.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

namespace pathformer {
namespace {

constexpr const char* kInputNames[] = {"free", "n_prefix", "cell", "goal", "phase", "task",
                                       "final", "prev_move", "t", "past_k", "past_v", "coarse_in"};
// Graphs exported since the value-guided beam also output "remaining" ([B, N], the auxiliary
// head's remaining-steps estimate) after the logits; older graphs have the first form.
constexpr const char* kOutputNames[] = {"logits", "present_k", "present_v"};
constexpr const char* kOutputNamesRemaining[] = {"logits", "remaining", "present_k", "present_v"};
constexpr int kNumInputs = 11;
constexpr int kNumOutputs = 3;
// Graphs of models with a coarse occupancy patch take one more input, "coarse_in" [1, C] (C = 0:
// the graph computes the coarse grid from `free`; otherwise the grid it returned before), and
// return the grid as a last output, "coarse_out" [1, C_grid].
constexpr const char* kCoarseOutputName = "coarse_out";

}  // namespace

int PhaseId(const std::string& name) {
  for (std::size_t i = 0; i < kPhaseNames.size(); ++i) {
    if (name == kPhaseNames[i]) return static_cast<int>(i);
  }
  return -1;
}

int TaskId(const std::string& name) {
  for (std::size_t i = 0; i < kTaskNames.size(); ++i) {
    if (name == kTaskNames[i]) return static_cast<int>(i);
  }
  return -1;
}

struct OnnxPolicy::OrtState {
  Ort::Env env{ORT_LOGGING_LEVEL_ERROR, "pathformer"};
  Ort::SessionOptions options;
  Ort::Session session{nullptr};
  Ort::MemoryInfo memory = Ort::MemoryInfo::CreateCpu(OrtArenaAllocator, OrtMemTypeDefault);
  Ort::RunOptions run_options;
};

OnnxPolicy::~OnnxPolicy() = default;

Status OnnxPolicy::LoadFromFile(const std::string& path, const Config& config,
                                std::unique_ptr<OnnxPolicy>* policy) {
  // Read the bytes ourselves: a clear NotFound for a missing file, and one code path for both.
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("model file " + path + " does not exist or cannot be read");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty()) return InvalidArgument("model file " + path + " is empty");
  return Create(bytes.data(), bytes.size(), &path, config, policy);
}

Status OnnxPolicy::LoadFromBytes(const void* data, std::size_t size, const Config& config,
                                 std::unique_ptr<OnnxPolicy>* policy) {
  if (data == nullptr || size == 0) return InvalidArgument("model bytes are empty");
  return Create(data, size, nullptr, config, policy);
}

Status OnnxPolicy::Create(const void* data, std::size_t size, const std::string* path,
                          const Config& config, std::unique_ptr<OnnxPolicy>* policy) {
  const std::string what = path ? "model " + *path : std::string("embedded model");
  if (policy == nullptr) return InvalidArgument("policy output pointer is null");
  if (config.intra_op_threads < 1) return InvalidArgument("intra_op_threads must be >= 1");
  if (config.max_batch < 1) return InvalidArgument("max_batch must be >= 1");
  if (config.max_steps < 0) return InvalidArgument("max_steps must be >= 0");
  if (config.max_tokens_per_step < 1) return InvalidArgument("max_tokens_per_step must be >= 1");
  if (config.graph_optimization_level != 0 && config.graph_optimization_level != 1 &&
      config.graph_optimization_level != 2 && config.graph_optimization_level != 99) {
    return InvalidArgument("graph_optimization_level must be 0, 1, 2 or 99");
  }
  std::unique_ptr<OnnxPolicy> p(new OnnxPolicy());
  p->config_ = config;
  try {
    p->ort_ = std::make_unique<OrtState>();
    Ort::SessionOptions& so = p->ort_->options;
    so.SetIntraOpNumThreads(config.intra_op_threads);
    so.SetInterOpNumThreads(1);
    so.SetExecutionMode(ORT_SEQUENTIAL);
    switch (config.graph_optimization_level) {
      case 0: so.SetGraphOptimizationLevel(GraphOptimizationLevel::ORT_DISABLE_ALL); break;
      case 1: so.SetGraphOptimizationLevel(GraphOptimizationLevel::ORT_ENABLE_BASIC); break;
      case 2: so.SetGraphOptimizationLevel(GraphOptimizationLevel::ORT_ENABLE_EXTENDED); break;
      default: so.SetGraphOptimizationLevel(GraphOptimizationLevel::ORT_ENABLE_ALL); break;
    }
    if (!config.cpu_mem_arena) so.DisableCpuMemArena();
    if (!config.mem_pattern) so.DisableMemPattern();
    so.SetLogSeverityLevel(3);
    p->ort_->session = Ort::Session(p->ort_->env, data, size, so);
  } catch (const Ort::Exception& e) {
    std::string msg = e.what();
    msg = msg.substr(0, std::min<std::size_t>(msg.find('\n'), 300));
    return InvalidArgument("cannot load " + what + " (corrupt or not an ONNX model): " + msg);
  } catch (const std::exception& e) {
    return Internal("cannot load " + what + ": " + e.what());
  }
  Status s = p->ReadMetadata(config.expected_lattice ? *config.expected_lattice
                                                     : DefaultLatticeSpec());
  if (!s.ok()) return Status(s.code(), what + ": " + s.message());

  const PolicyModelInfo& mi = p->info_;
  p->max_steps_ = config.max_steps > 0 ? config.max_steps : mi.t_max;
  p->max_tokens_ = mi.n_prefix + p->max_steps_;
  const std::size_t kv = static_cast<std::size_t>(mi.n_layers) * config.max_batch * mi.n_heads *
                         p->max_tokens_ * mi.head_dim;
  for (int i = 0; i < 2; ++i) {
    p->k_[i].assign(kv, 0.0f);
    p->v_[i].assign(kv, 0.0f);
  }
  // Token rows: every batch row may feed up to max_tokens_per_step tokens in one call.
  const std::size_t b = static_cast<std::size_t>(config.max_batch) * config.max_tokens_per_step;
  p->free_.assign(mi.lattice.num_cells(), 0);
  p->cell_.assign(3 * b, 0);
  p->goal_.assign(3 * b, 0);
  for (auto* f : {&p->phase_, &p->task_, &p->final_, &p->prev_, &p->t_}) f->assign(b, 0);
  p->logits_.assign(b * kNumLogits, 0.0f);
  p->remaining_.assign(b, 0.0f);
  p->coarse_.assign(static_cast<std::size_t>(mi.coarse_grid_size), 0.0f);
  if (config.cache_scene_prefix && mi.n_prefix > 0) {
    const std::size_t pre = static_cast<std::size_t>(mi.n_layers) * mi.n_heads * mi.n_prefix * mi.head_dim;
    p->prefix_free_.assign(mi.lattice.num_cells(), 0);
    p->prefix_k_.assign(pre, 0.0f);
    p->prefix_v_.assign(pre, 0.0f);
  }
  *policy = std::move(p);
  return Status::Ok();
}

Status OnnxPolicy::ReadMetadata(const LatticeSpec& expected) {
  enum { kFmt, kLattice, kModelCfg, kNPrefix, kTMax, kMoves_, kPhases, kTasks, kDecode, kVersion,
         kUrdf, kTaskCfg, kCount };
  std::string meta[kCount];
  const char* keys[kCount] = {"format", "lattice", "model_config", "n_prefix", "t_max", "moves",
                              "phases", "tasks", "decode", "pathformer_version", "urdf_sha256",
                              "task_config"};
  bool present[kCount] = {};
  try {
    Ort::AllocatorWithDefaultOptions alloc;
    Ort::ModelMetadata md = ort_->session.GetModelMetadata();
    for (int i = 0; i < kCount; ++i) {
      Ort::AllocatedStringPtr v = md.LookupCustomMetadataMapAllocated(keys[i], alloc);
      if (v) {
        meta[i] = v.get();
        present[i] = true;
      }
    }
    // Graph signature: the names the runtime feeds and fetches.
    const std::size_t n_in = ort_->session.GetInputCount();
    const std::size_t n_out = ort_->session.GetOutputCount();
    info_.has_coarse = n_in == kNumInputs + 1;
    const std::size_t n_base_out = n_out - (info_.has_coarse ? 1 : 0);
    if ((n_in != kNumInputs && !info_.has_coarse) ||
        (n_base_out != kNumOutputs && n_base_out != kNumOutputs + 1)) {
      return FailedPrecondition("graph has " + std::to_string(n_in) + " inputs and " +
                                std::to_string(n_out) + " outputs, not the PathFormer step graph's " +
                                "11 and 3 (or 4 with `remaining`; one more of each with a coarse patch)");
    }
    info_.has_remaining = n_base_out == kNumOutputs + 1;
    const char* const* base_names = info_.has_remaining ? kOutputNamesRemaining : kOutputNames;
    const char* out_names[kNumOutputs + 2];
    for (std::size_t i = 0; i < n_base_out; ++i) out_names[i] = base_names[i];
    out_names[n_base_out] = kCoarseOutputName;
    for (std::size_t i = 0; i < n_in; ++i) {
      Ort::AllocatedStringPtr name = ort_->session.GetInputNameAllocated(i, alloc);
      if (std::strcmp(name.get(), kInputNames[i]) != 0) {
        return FailedPrecondition(std::string("graph input ") + std::to_string(i) + " is '" +
                                  name.get() + "', expected '" + kInputNames[i] + "'");
      }
    }
    for (std::size_t i = 0; i < n_out; ++i) {
      Ort::AllocatedStringPtr name = ort_->session.GetOutputNameAllocated(i, alloc);
      if (std::strcmp(name.get(), out_names[i]) != 0) {
        return FailedPrecondition(std::string("graph output ") + std::to_string(i) + " is '" +
                                  name.get() + "', expected '" + out_names[i] + "'");
      }
    }
    if (info_.has_coarse) {
      const std::vector<std::int64_t> shape =
          ort_->session.GetOutputTypeInfo(n_out - 1).GetTensorTypeAndShapeInfo().GetShape();
      if (shape.size() != 2 || shape[0] != 1 || shape[1] < 1 || shape[1] > (1 << 24)) {
        return FailedPrecondition("graph output coarse_out must have the static shape [1, C]");
      }
      info_.coarse_grid_size = static_cast<int>(shape[1]);
    }
  } catch (const Ort::Exception& e) {
    return Internal(std::string("cannot read model metadata: ") + e.what());
  }
  ModelMetadataMap map;
  for (int i = 0; i < kCount; ++i) {
    if (present[i]) map[keys[i]] = meta[i];
  }
  Status parsed = ParseModelMetadata(map, expected, &info_);
  if (!parsed.ok()) return parsed;
  const PolicyModelInfo& mi = info_;
  // The KV-cache shape the graph declares must agree with model_config.
  try {
    auto shape = ort_->session.GetInputTypeInfo(9).GetTensorTypeAndShapeInfo().GetShape();
    if (shape.size() != 5 || (shape[0] >= 0 && shape[0] != mi.n_layers) ||
        (shape[2] >= 0 && shape[2] != mi.n_heads) || (shape[4] >= 0 && shape[4] != mi.head_dim)) {
      return FailedPrecondition("past_k shape of the graph disagrees with model_config");
    }
  } catch (const Ort::Exception& e) {
    return Internal(std::string("cannot read graph input shapes: ") + e.what());
  }
  return Status::Ok();
}

std::size_t OnnxPolicy::RowStride() const {
  return static_cast<std::size_t>(info_.n_heads) * cache_len_ * info_.head_dim;
}

Status OnnxPolicy::BeginEpisode(const std::uint8_t* free, std::size_t num_cells) {
  if (free == nullptr || num_cells != free_.size()) {
    return InvalidArgument("free mask has " + std::to_string(num_cells) +
                           " cells, the model's lattice has " + std::to_string(free_.size()));
  }
  bool same_map = true;
  for (std::size_t i = 0; i < num_cells; ++i) {
    const std::uint8_t f = free[i] ? 1 : 0;
    same_map = same_map && f == free_[i];
    free_[i] = f;
  }
  // The coarse grid is a function of the free mask alone: kept while the map is unchanged.
  coarse_valid_ = coarse_valid_ && same_map;
  prefix_hit_ = prefix_valid_ && std::memcmp(prefix_free_.data(), free_.data(), num_cells) == 0;
  cache_len_ = 0;
  cache_batch_ = 0;
  cur_ = 0;
  episode_open_ = true;
  return Status::Ok();
}

Status OnnxPolicy::StepTokens(const StepFeatures* tokens, int batch, int n_tokens,
                              float* logits_out, float* remaining_out) {
  if (!episode_open_) return FailedPrecondition("Step() before BeginEpisode()");
  if (tokens == nullptr || logits_out == nullptr) return InvalidArgument("null step buffers");
  if (remaining_out != nullptr && !info_.has_remaining) {
    return FailedPrecondition("this model's graph has no `remaining` output");
  }
  if (batch < 1 || batch > config_.max_batch) {
    return InvalidArgument("batch " + std::to_string(batch) + " outside [1, " +
                           std::to_string(config_.max_batch) + "]");
  }
  if (n_tokens < 1 || n_tokens > config_.max_tokens_per_step) {
    return InvalidArgument("tokens per row " + std::to_string(n_tokens) + " outside [1, " +
                           std::to_string(config_.max_tokens_per_step) + "]");
  }
  if (cache_len_ > 0 && batch != cache_batch_) {
    return InvalidArgument("batch " + std::to_string(batch) + " differs from the cache's " +
                           std::to_string(cache_batch_) + " rows (ReorderCache first)");
  }
  const PolicyModelInfo& mi = info_;
  const std::size_t pre_block = static_cast<std::size_t>(info_.n_prefix) * info_.head_dim;  // one (l, b, h)
  if (cache_len_ == 0 && prefix_hit_ && info_.n_prefix > 0) {
    // Start from the cached prefix: every row's past is the same n_prefix tokens.
    for (auto [kv, pre] : {std::pair{&k_, &prefix_k_}, std::pair{&v_, &prefix_v_}}) {
      float* dst = (*kv)[cur_].data();
      for (int l = 0; l < mi.n_layers; ++l)
        for (int b = 0; b < batch; ++b)
          for (int h = 0; h < mi.n_heads; ++h) {
            const float* src = pre->data() + (static_cast<std::size_t>(l) * mi.n_heads + h) * pre_block;
            std::copy(src, src + pre_block,
                      dst + ((static_cast<std::size_t>(l) * batch + b) * mi.n_heads + h) * pre_block);
          }
    }
    cache_len_ = info_.n_prefix;
    cache_batch_ = batch;
  }
  const int emit_prefix = cache_len_ == 0 ? info_.n_prefix : 0;
  const int p_in = cache_len_;
  const int p_out = p_in + emit_prefix + n_tokens;
  if (p_out > max_tokens_) {
    return OutOfRange("KV cache full: " + std::to_string(p_out) + " tokens > reserved " +
                      std::to_string(max_tokens_));
  }
  const int rows = batch * n_tokens;
  for (int b = 0; b < rows; ++b) {
    const StepFeatures& r = tokens[b];
    for (int a = 0; a < 3; ++a) {
      cell_[3 * b + a] = r.cell[a];
      goal_[3 * b + a] = r.goal[a];
    }
    phase_[b] = r.phase;
    task_[b] = r.task;
    final_[b] = r.final ? 1 : 0;
    prev_[b] = r.prev_move;
    t_[b] = r.t;
  }
  n_prefix_feed_ = emit_prefix;
  const std::int64_t B = batch;
  const std::int64_t N = n_tokens;
  const std::int64_t free_shape[3] = {mi.lattice.sx(), mi.lattice.sy(), mi.lattice.sz()};
  const std::int64_t one[1] = {1};
  const std::int64_t bn3[3] = {B, N, 3};
  const std::int64_t bn[2] = {B, N};
  const std::int64_t past_shape[5] = {mi.n_layers, B, mi.n_heads, p_in, mi.head_dim};
  const std::int64_t present_shape[5] = {mi.n_layers, B, mi.n_heads, p_out, mi.head_dim};
  const std::int64_t logits_shape[3] = {B, N, kNumLogits};
  const std::size_t past_n = static_cast<std::size_t>(mi.n_layers) * B * mi.n_heads * p_in *
                             mi.head_dim;
  const std::size_t present_n = static_cast<std::size_t>(mi.n_layers) * B * mi.n_heads * p_out *
                                mi.head_dim;
  const int nxt = 1 - cur_;
  try {
    const OrtMemoryInfo* mem = ort_->memory;
    Ort::Value inputs[kNumInputs + 1] = {
        Ort::Value::CreateTensor<std::uint8_t>(mem, free_.data(), free_.size(), free_shape, 3),
        Ort::Value::CreateTensor<std::int64_t>(mem, &n_prefix_feed_, 1, one, 1),
        Ort::Value::CreateTensor<std::int64_t>(mem, cell_.data(), 3 * rows, bn3, 3),
        Ort::Value::CreateTensor<std::int64_t>(mem, goal_.data(), 3 * rows, bn3, 3),
        Ort::Value::CreateTensor<std::int64_t>(mem, phase_.data(), rows, bn, 2),
        Ort::Value::CreateTensor<std::int64_t>(mem, task_.data(), rows, bn, 2),
        Ort::Value::CreateTensor<std::int64_t>(mem, final_.data(), rows, bn, 2),
        Ort::Value::CreateTensor<std::int64_t>(mem, prev_.data(), rows, bn, 2),
        Ort::Value::CreateTensor<std::int64_t>(mem, t_.data(), rows, bn, 2),
        Ort::Value::CreateTensor<float>(mem, k_[cur_].data(), past_n, past_shape, 5),
        Ort::Value::CreateTensor<float>(mem, v_[cur_].data(), past_n, past_shape, 5),
        Ort::Value{nullptr},
    };
    // Coarse grid: fed back when this map's was computed; else an empty input asks the graph to
    // compute it, fetched into coarse_ (never input and output of one call).
    const bool compute_coarse = mi.has_coarse && !coarse_valid_;
    const std::int64_t coarse_shape[2] = {1, compute_coarse ? 0 : mi.coarse_grid_size};
    if (mi.has_coarse) {
      inputs[kNumInputs] = Ort::Value::CreateTensor<float>(
          mem, coarse_.data(), static_cast<std::size_t>(coarse_shape[1]), coarse_shape, 2);
    }
    // The remaining estimate is fetched only when asked for (a graph without it must not be
    // asked); the outputs go in the graph's order either way.
    Ort::Value outputs[kNumOutputs + 2] = {Ort::Value{nullptr}, Ort::Value{nullptr},
                                           Ort::Value{nullptr}, Ort::Value{nullptr},
                                           Ort::Value{nullptr}};
    const char* out_names[kNumOutputs + 2];
    int n_out = 0;
    out_names[n_out] = "logits";
    outputs[n_out++] = Ort::Value::CreateTensor<float>(mem, logits_.data(), rows * kNumLogits, logits_shape, 3);
    if (remaining_out != nullptr) {
      out_names[n_out] = "remaining";
      outputs[n_out++] = Ort::Value::CreateTensor<float>(mem, remaining_.data(), rows, bn, 2);
    }
    out_names[n_out] = "present_k";
    outputs[n_out++] = Ort::Value::CreateTensor<float>(mem, k_[nxt].data(), present_n, present_shape, 5);
    out_names[n_out] = "present_v";
    outputs[n_out++] = Ort::Value::CreateTensor<float>(mem, v_[nxt].data(), present_n, present_shape, 5);
    if (compute_coarse) {
      const std::int64_t grid_shape[2] = {1, mi.coarse_grid_size};
      out_names[n_out] = kCoarseOutputName;
      outputs[n_out++] = Ort::Value::CreateTensor<float>(mem, coarse_.data(), coarse_.size(), grid_shape, 2);
    }
    ort_->session.Run(ort_->run_options, kInputNames, inputs, kNumInputs + (mi.has_coarse ? 1 : 0),
                      out_names, outputs, n_out);
    if (compute_coarse) coarse_valid_ = true;
  } catch (const Ort::Exception& e) {
    episode_open_ = false;
    return Internal(std::string("policy step failed: ") + e.what());
  }
  std::copy(logits_.begin(), logits_.begin() + rows * kNumLogits, logits_out);
  if (remaining_out != nullptr) std::copy(remaining_.begin(), remaining_.begin() + rows, remaining_out);
  if (emit_prefix > 0 && !prefix_k_.empty()) {
    // Remember this scene's prefix: row 0's first n_prefix tokens of present [L, B, H, p_out, dh].
    const std::size_t row_block = static_cast<std::size_t>(p_out) * mi.head_dim;
    for (auto [kv, pre] : {std::pair{&k_, &prefix_k_}, std::pair{&v_, &prefix_v_}}) {
      const float* src = (*kv)[nxt].data();
      for (int l = 0; l < mi.n_layers; ++l)
        for (int h = 0; h < mi.n_heads; ++h) {
          const float* s0 = src + ((static_cast<std::size_t>(l) * batch + 0) * mi.n_heads + h) * row_block;
          std::copy(s0, s0 + pre_block, pre->data() + (static_cast<std::size_t>(l) * mi.n_heads + h) * pre_block);
        }
    }
    prefix_free_ = free_;
    prefix_valid_ = true;
  }
  cache_len_ = p_out;
  cache_batch_ = batch;
  cur_ = nxt;
  tokens_fed_ += rows;
  return Status::Ok();
}

Status OnnxPolicy::TruncateCache(int len) {
  if (!episode_open_ || cache_len_ == 0) return FailedPrecondition("TruncateCache() on an empty cache");
  if (len < 1 || len > cache_len_) {
    return InvalidArgument("TruncateCache: length " + std::to_string(len) + " outside [1, " +
                           std::to_string(cache_len_) + "]");
  }
  if (len == cache_len_) return Status::Ok();
  // [L, B, H, P, dh]: compact every (layer, row, head) block of P * dh floats to len * dh in
  // place; destinations never pass their sources, so a forward copy is safe.
  const std::size_t blocks = static_cast<std::size_t>(info_.n_layers) * cache_batch_ * info_.n_heads;
  const std::size_t old_n = static_cast<std::size_t>(cache_len_) * info_.head_dim;
  const std::size_t new_n = static_cast<std::size_t>(len) * info_.head_dim;
  for (auto* kv : {&k_, &v_}) {
    float* base = (*kv)[cur_].data();
    for (std::size_t i = 1; i < blocks; ++i) {
      std::copy(base + i * old_n, base + i * old_n + new_n, base + i * new_n);
    }
  }
  cache_len_ = len;
  return Status::Ok();
}

Status OnnxPolicy::SaveCache(CacheSnapshot* out) const {
  if (out == nullptr) return InvalidArgument("SaveCache: null snapshot");
  if (!episode_open_ || cache_len_ == 0) return FailedPrecondition("SaveCache() on an empty cache");
  const std::size_t n = static_cast<std::size_t>(info_.n_layers) * cache_batch_ * RowStride();
  out->k.assign(k_[cur_].begin(), k_[cur_].begin() + n);
  out->v.assign(v_[cur_].begin(), v_[cur_].begin() + n);
  out->len = cache_len_;
  out->batch = cache_batch_;
  return Status::Ok();
}

Status OnnxPolicy::RestoreCache(const CacheSnapshot& in) {
  if (!episode_open_) return FailedPrecondition("RestoreCache() outside an episode");
  const std::size_t n = static_cast<std::size_t>(info_.n_layers) * in.batch * info_.n_heads * in.len * info_.head_dim;
  if (in.len < 1 || in.len > max_steps_ + info_.n_prefix || in.batch < 1 || in.batch > config_.max_batch ||
      in.k.size() != n || in.v.size() != n) {
    return InvalidArgument("RestoreCache: snapshot does not fit this policy's cache");
  }
  std::copy(in.k.begin(), in.k.end(), k_[cur_].begin());
  std::copy(in.v.begin(), in.v.end(), v_[cur_].begin());
  cache_len_ = in.len;
  cache_batch_ = in.batch;
  return Status::Ok();
}

Status OnnxPolicy::ReorderCache(const int* parents, int new_batch) {
  if (!episode_open_ || cache_len_ == 0) return FailedPrecondition("ReorderCache() on an empty cache");
  if (parents == nullptr || new_batch < 1 || new_batch > config_.max_batch) {
    return InvalidArgument("ReorderCache: new batch " + std::to_string(new_batch) +
                           " outside [1, " + std::to_string(config_.max_batch) + "]");
  }
  for (int i = 0; i < new_batch; ++i) {
    if (parents[i] < 0 || parents[i] >= cache_batch_) {
      return InvalidArgument("ReorderCache: parent " + std::to_string(parents[i]) +
                             " outside the cache's " + std::to_string(cache_batch_) + " rows");
    }
  }
  // [L, B, H, P, dh]: the (layer, row) blocks of H * P * dh floats are contiguous.
  const std::size_t stride = RowStride();
  const int nxt = 1 - cur_;
  for (auto* kv : {&k_, &v_}) {
    const float* src = (*kv)[cur_].data();
    float* dst = (*kv)[nxt].data();
    for (int l = 0; l < info_.n_layers; ++l) {
      for (int i = 0; i < new_batch; ++i) {
        const float* s = src + (static_cast<std::size_t>(l) * cache_batch_ + parents[i]) * stride;
        std::copy(s, s + stride, dst + (static_cast<std::size_t>(l) * new_batch + i) * stride);
      }
    }
  }
  cache_batch_ = new_batch;
  cur_ = nxt;
  return Status::Ok();
}

}  // namespace pathformer
