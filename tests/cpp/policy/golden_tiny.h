// Test helper: tests/data/golden_tiny.json (written by `python -m pathformer.golden`) as C++
// values, plus the tiny model's path. Header-only, shared by the policy and planning tests.
#pragma once

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pathformer/lattice/lattice_spec.h"
#include "pathformer/planning/lattice_decoder.h"
#include "pathformer/policy/onnx_policy.h"

namespace pathformer::testing {

inline std::string TinyModelPath() { return std::string(PATHFORMER_TEST_DATA) + "/tiny_model.onnx"; }

struct GoldenCase {
  DecodeRequest request;  // request.free points at GoldenTiny::free
  std::vector<Cell> greedy_path, beam_path;
  std::vector<Cell> beam_path_no_leg_best;  // golden_leg_*.json: the beam without leg_best
  bool greedy_terminated = false, beam_terminated = false;
  std::vector<std::vector<double>> greedy_logits;  // raw logits of the first greedy steps
  std::vector<double> greedy_remaining;  // the graph's `remaining` output at those steps (if any)
};

struct GoldenTiny {
  std::vector<std::uint8_t> free;
  int t_max = 0;
  int beam = 0;
  double value_weight = 0.0;  // decoder settings the beam paths were made with
  double turn_penalty = 0.0;
  std::string select = "score";
  bool merge = false;
  bool leg_stop = false;
  bool closed = false;
  std::vector<GoldenCase> cases;
};

inline std::vector<Cell> CellsFromJson(const nlohmann::json& j) {
  std::vector<Cell> out;
  for (const auto& c : j) out.push_back({c[0].get<int>(), c[1].get<int>(), c[2].get<int>()});
  return out;
}

// Loads tests/data/<name> (pathformer.golden). Returns false if the file is missing or malformed.
// The GoldenTiny must not move afterwards (requests point at its free mask): hold it in a
// unique_ptr or a static.
inline bool LoadGolden(const std::string& name, GoldenTiny* g) {
  std::ifstream in(std::string(PATHFORMER_TEST_DATA) + "/" + name);
  if (!in) return false;
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) return false;
  const std::string free = j["free"].get<std::string>();
  g->free.resize(free.size());
  for (std::size_t i = 0; i < free.size(); ++i) g->free[i] = free[i] == '1' ? 1 : 0;
  g->t_max = j["t_max"].get<int>();
  g->beam = j["decode"]["beam"].get<int>();
  g->value_weight = j["decode"].value("value_weight", 0.0);
  g->turn_penalty = j["decode"].value("turn_penalty", 0.0);
  g->select = j["decode"].value("select", std::string("score"));
  g->merge = j["decode"].value("merge", false);
  g->leg_stop = j["decode"].value("leg_stop", false);
  g->closed = j["decode"].value("closed", false);
  for (const auto& c : j["cases"]) {
    GoldenCase gc;
    gc.request.free = &g->free;
    gc.request.start = {c["start"][0].get<int>(), c["start"][1].get<int>(), c["start"][2].get<int>()};
    for (const auto& w : c["waypoints"]) {
      gc.request.waypoints.push_back(
          {w["cell"][0].get<int>(), w["cell"][1].get<int>(), w["cell"][2].get<int>()});
      gc.request.phases.push_back(PhaseId(w["phase"].get<std::string>()));
    }
    gc.request.task = TaskId(c["task"].get<std::string>());
    gc.greedy_path = CellsFromJson(c["greedy_path"]);
    gc.beam_path = CellsFromJson(c["beam_path"]);
    if (c.contains("beam_path_no_leg_best")) gc.beam_path_no_leg_best = CellsFromJson(c["beam_path_no_leg_best"]);
    gc.greedy_terminated = c["greedy_terminated"].get<bool>();
    gc.beam_terminated = c["beam_terminated"].get<bool>();
    for (const auto& row : c["greedy_logits"]) gc.greedy_logits.push_back(row.get<std::vector<double>>());
    if (c.contains("greedy_remaining")) gc.greedy_remaining = c["greedy_remaining"].get<std::vector<double>>();
    g->cases.push_back(std::move(gc));
  }
  return !g->cases.empty();
}

// The tiny model's golden file (its graph predates the `remaining` output).
inline bool LoadGoldenTiny(GoldenTiny* g) { return LoadGolden("golden_tiny.json", g); }

}  // namespace pathformer::testing
