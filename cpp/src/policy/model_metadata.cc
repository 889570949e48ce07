#include "pathformer/policy/model_metadata.h"

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <utility>

#include <nlohmann/json.hpp>

namespace pathformer {
namespace {

constexpr const char* kFormat = "pathformer-step-v1";

bool ParseInt(const std::string& s, int* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (errno != 0 || end != s.c_str() + s.size() || v < 0 || v > (1L << 30)) return false;
  *out = static_cast<int>(v);
  return true;
}

bool JsonInt(const nlohmann::json& j, const char* key, int* out) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_number_integer()) return false;
  *out = it->get<int>();
  return true;
}

template <std::size_t N>
bool VocabularyMatches(const std::string& text, const std::array<const char*, N>& names) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_array() || j.size() != N) return false;
  for (std::size_t i = 0; i < N; ++i) {
    if (!j[i].is_string() || j[i].get<std::string>() != names[i]) return false;
  }
  return true;
}

std::string SpecToString(const LatticeSpec& s) {
  return "{res " + std::to_string(s.resolution_m) + " m, x [" + std::to_string(s.x_min) + ", " +
         std::to_string(s.x_max) + "], y [" + std::to_string(s.y_min) + ", " +
         std::to_string(s.y_max) + "], z [" + std::to_string(s.z_min) + ", " +
         std::to_string(s.z_max) + "]}";
}

}  // namespace

Status ParseModelMetadata(const ModelMetadataMap& map, const LatticeSpec& expected, PolicyModelInfo* info) {
  enum { kFmt, kLattice, kModelCfg, kNPrefix, kTMax, kMoves_, kPhases, kTasks, kDecode, kVersion,
         kUrdf, kTaskCfg, kCount };
  const char* keys[kCount] = {"format", "lattice", "model_config", "n_prefix", "t_max", "moves",
                              "phases", "tasks", "decode", "pathformer_version", "urdf_sha256",
                              "task_config"};
  std::string meta[kCount];
  bool present[kCount] = {};
  for (int i = 0; i < kCount; ++i) {
    auto it = map.find(keys[i]);
    if (it == map.end()) continue;
    meta[i] = it->second;
    present[i] = true;
  }
  std::string missing;
  for (int i : {kFmt, kLattice, kModelCfg, kNPrefix, kTMax}) {
    if (!present[i]) missing += (missing.empty() ? "" : ", ") + std::string(keys[i]);
  }
  if (!missing.empty()) {
    return FailedPrecondition("model metadata lacks " + missing + ": not a PathFormer step graph");
  }
  if (meta[kFmt] != kFormat) {
    return FailedPrecondition("model format is '" + meta[kFmt] + "', expected '" + kFormat + "'");
  }
  PolicyModelInfo& mi = *info;
  mi.format = meta[kFmt];
  mi.pathformer_version = meta[kVersion];
  mi.urdf_sha256 = meta[kUrdf];
  mi.task_config_json = meta[kTaskCfg];
  std::string err;
  if (!ParseLatticeSpec(meta[kLattice], &mi.lattice, &err)) {
    return FailedPrecondition("model lattice metadata: " + err);
  }
  if (!(mi.lattice == expected)) {
    return FailedPrecondition("model was trained on lattice " + SpecToString(mi.lattice) +
                              ", but the runtime expects " + SpecToString(expected));
  }
  if (present[kMoves_]) {
    nlohmann::json j = nlohmann::json::parse(meta[kMoves_], nullptr, false);
    bool ok = !j.is_discarded() && j.is_array() && j.size() == kMoves.size();
    for (std::size_t i = 0; ok && i < kMoves.size(); ++i) {
      ok = j[i].is_array() && j[i].size() == 3 && j[i][0] == kMoves[i][0] &&
           j[i][1] == kMoves[i][1] && j[i][2] == kMoves[i][2];
    }
    if (!ok) return FailedPrecondition("model move vocabulary differs from the runtime's");
  }
  if (present[kPhases] && !VocabularyMatches(meta[kPhases], kPhaseNames)) {
    return FailedPrecondition("model phase vocabulary differs from the runtime's");
  }
  if (present[kTasks] && !VocabularyMatches(meta[kTasks], kTaskNames)) {
    return FailedPrecondition("model task vocabulary differs from the runtime's");
  }
  nlohmann::json cfg = nlohmann::json::parse(meta[kModelCfg], nullptr, false);
  if (cfg.is_discarded() || !cfg.is_object() || !JsonInt(cfg, "n_layers", &mi.n_layers) ||
      !JsonInt(cfg, "n_heads", &mi.n_heads) || !JsonInt(cfg, "d_model", &mi.d_model) ||
      mi.n_layers < 1 || mi.n_heads < 1 || mi.d_model < 1 || mi.d_model % mi.n_heads != 0) {
    return FailedPrecondition("model_config metadata lacks valid n_layers / n_heads / d_model");
  }
  mi.head_dim = mi.d_model / mi.n_heads;
  if (cfg.contains("value_target")) {
    const nlohmann::json& vt = cfg["value_target"];
    if (!vt.is_string() || (vt != "total" && vt != "subgoal")) {
      return FailedPrecondition("model_config metadata value_target must be \"total\" or \"subgoal\"");
    }
    mi.remaining_to_subgoal = vt == "subgoal";
  }
  if (!ParseInt(meta[kNPrefix], &mi.n_prefix) || !ParseInt(meta[kTMax], &mi.t_max) ||
      mi.t_max < 1) {
    return FailedPrecondition("n_prefix / t_max metadata is not a valid integer");
  }
  mi.decode.t_max = mi.t_max;
  if (present[kDecode]) {
    nlohmann::json d = nlohmann::json::parse(meta[kDecode], nullptr, false);
    if (d.is_discarded() || !d.is_object()) {
      return FailedPrecondition("decode metadata is not a JSON object");
    }
    JsonInt(d, "beam", &mi.decode.beam);
    JsonInt(d, "t_max", &mi.decode.t_max);
    if (d.contains("alpha") && d["alpha"].is_number()) mi.decode.alpha = d["alpha"].get<double>();
    if (d.contains("beta") && d["beta"].is_number()) mi.decode.beta = d["beta"].get<double>();
    if (d.contains("value_weight") && d["value_weight"].is_number()) {
      mi.decode.value_weight = d["value_weight"].get<double>();
    }
    if (d.contains("turn_penalty") && d["turn_penalty"].is_number()) {
      mi.decode.turn_penalty = d["turn_penalty"].get<double>();
    }
    if (!(mi.decode.turn_penalty >= 0.0) || !std::isfinite(mi.decode.turn_penalty)) {
      return FailedPrecondition("decode metadata turn_penalty must be a finite number >= 0");
    }
    if (d.contains("select")) {
      const nlohmann::json& sel = d["select"];
      if (sel.is_string() && sel.get<std::string>() == "score") {
        mi.decode.select = BeamSelect::kScore;
      } else if (sel.is_string() && sel.get<std::string>() == "shortest") {
        mi.decode.select = BeamSelect::kShortest;
      } else {
        return FailedPrecondition("decode metadata select must be \"score\" or \"shortest\"");
      }
    }
    if (d.contains("merge")) {
      if (!d["merge"].is_boolean()) return FailedPrecondition("decode metadata merge must be true or false");
      mi.decode.merge = d["merge"].get<bool>();
      if (mi.decode.merge && mi.decode.select != BeamSelect::kShortest) {
        return FailedPrecondition("decode metadata merge needs select \"shortest\"");
      }
    }
    if (d.contains("leg_stop")) {
      if (!d["leg_stop"].is_boolean()) return FailedPrecondition("decode metadata leg_stop must be true or false");
      mi.decode.leg_stop = d["leg_stop"].get<bool>();
      if (mi.decode.leg_stop && mi.decode.select != BeamSelect::kShortest) {
        return FailedPrecondition("decode metadata leg_stop needs select \"shortest\"");
      }
    }
    if (d.contains("closed")) {
      if (!d["closed"].is_boolean()) return FailedPrecondition("decode metadata closed must be true or false");
      mi.decode.closed = d["closed"].get<bool>();
      if (mi.decode.closed && !mi.decode.leg_stop) {
        return FailedPrecondition("decode metadata closed needs leg_stop");
      }
    }
    // "dominance" (a merge rule across arriving moves) was measured and dropped from the decoder;
    // exported files carry it switched off. A file that asks for it cannot be decoded as exported.
    if (d.contains("dominance") && !(d["dominance"].is_boolean() && !d["dominance"].get<bool>())) {
      return FailedPrecondition("decode metadata dominance must be false (the rule is not implemented)");
    }
    if (d.contains("rollout")) {
      if (!d["rollout"].is_boolean()) return FailedPrecondition("decode metadata rollout must be true or false");
      mi.decode.rollout = d["rollout"].get<bool>();
    }
    for (auto [key, dst] : {std::pair{"rollout_tau", &mi.decode.rollout_tau},
                            std::pair{"rollout_turn_cost", &mi.decode.rollout_turn_cost}}) {
      if (!d.contains(key)) continue;
      if (!d[key].is_number() || !(d[key].get<double>() >= 0.0) || !std::isfinite(d[key].get<double>())) {
        return FailedPrecondition(std::string("decode metadata ") + key + " must be a finite number >= 0");
      }
      *dst = d[key].get<double>();
    }
    if (d.contains("rollout_width")) {
      if (!d["rollout_width"].is_number_integer() || d["rollout_width"].get<int>() < 1 ||
          d["rollout_width"].get<int>() > kNumMoves) {
        return FailedPrecondition("decode metadata rollout_width must be an integer in [1, 6]");
      }
      mi.decode.rollout_width = d["rollout_width"].get<int>();
    }
    if (d.contains("rollout_slack")) {
      const nlohmann::json& sl = d["rollout_slack"];
      if (!sl.is_array() || sl.size() != 2 || !sl[0].is_number_integer() || !sl[1].is_number_integer() ||
          sl[0].get<int>() < 0 || sl[1].get<int>() < 0) {
        return FailedPrecondition("decode metadata rollout_slack must be two integers >= 0");
      }
      mi.decode.rollout_slack_factor = sl[0].get<int>();
      mi.decode.rollout_slack_moves = sl[1].get<int>();
    } else if (mi.decode.rollout) {
      return FailedPrecondition("decode metadata rollout needs rollout_slack");
    }
    if (d.contains("leg_best")) {
      if (!d["leg_best"].is_boolean()) return FailedPrecondition("decode metadata leg_best must be true or false");
      mi.decode.leg_best = d["leg_best"].get<bool>();
      if (mi.decode.leg_best && !(mi.decode.rollout && mi.decode.leg_stop)) {
        return FailedPrecondition("decode metadata leg_best needs rollout and leg_stop");
      }
    }
    if (mi.decode.rollout && !(mi.decode.value_weight > 0.0)) {
      return FailedPrecondition("decode metadata rollout needs value_weight > 0");
    }
    if (!(mi.decode.value_weight >= 0.0) || (mi.decode.value_weight > 0.0 && !mi.has_remaining)) {
      return FailedPrecondition("decode metadata value_weight must be >= 0, and 0 for a graph "
                                "without the `remaining` output");
    }
  }
  return Status::Ok();
}

}  // namespace pathformer
