// pathformer_eval: the D1 evaluation of the policy by the C++ runtime, model alone (no A*
// fallback), in the file format of Python's `pathformer eval` (python_train/pathformer/
// evaluate.py): OUT/predictions.jsonl ({"id", "scene", "pred", "gt", "success", "terminated"} per
// line) and OUT/metrics.json ({"model": ..., "model_by_density": ..., "timing": ...}).
//
//   pathformer_eval --corpus DIR --split val|train|all --decoder greedy|beam [--beam 5]
//                   [--model PATH] [--limit N] [--t-max N] --out OUT
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "pathformer/planning/eval_corpus.h"
#include "pathformer/planning/lattice_decoder.h"
#include "pathformer/planning/path_metrics.h"
#include "pathformer/policy/embedded_model.h"
#include "pathformer/policy/onnx_policy.h"

namespace {

using namespace pathformer;
using Json = nlohmann::ordered_json;

constexpr const char* kUsage =
    "usage: pathformer_eval --corpus DIR --split val|train|all --decoder greedy|beam [--beam N]\n"
    "                       [--model PATH] [--limit N] [--t-max N] [--value-weight W]\n"
    "                       [--turn-penalty T] [--rollout true|false]\n"
    "                       [--rollout-tau T] [--rollout-width N] [--leg-best true|false]\n"
    "                       [--beam-prune X] [--rollout-draft N] [--rollout-rows N]\n"
    "                       [--beam-draft N] --out OUT\n"
    "Decodes every trajectory of the corpus split with the policy alone (no fallback) and writes\n"
    "OUT/predictions.jsonl and OUT/metrics.json like `pathformer eval`. Without --model the\n"
    "embedded model is used. The beam options default to the model's exported decoder defaults;\n"
    "--rollout-draft N: drafted moves a rollout verifies per policy call (0 = one move per call,\n"
    "the reference; default LatticeDecoder::Config's); --rollout-rows N: rollouts per shared call\n"
    "(capped by the policy's rows, beam x 2); --beam-draft N: the speculative beam (value head,\n"
    "no rollouts), up to N drafted moves per row and call (0 = one token per call, the default).\n";

struct Args {
  std::string corpus, split, decoder, model, out;
  int beam = 5;
  int limit = 0;
  int t_max = 0;  // 0 = the model's
  int rollout_width = 0;  // 0 = the model's
  std::optional<int> rollout_draft;  // LatticeDecoder::Config::rollout_speculative_draft; unset = its default
  int rollout_rows = 0;              // LatticeDecoder::Config::rollout_draft_rows; 0 = its default
  int beam_draft = 0;                // LatticeDecoder::Config::beam_speculative_draft; 0 = one token per call
  // Beam options; unset = the model's exported defaults.
  std::optional<double> value_weight, turn_penalty, rollout_tau;
  std::optional<bool> rollout, leg_best;
  std::optional<double> beam_prune;  // LatticeDecoder::Config::beam_prune; unset = 0, the exact beam
};

// A finite number >= 0, the whole string.
bool ParseNonNegativeReal(const std::string& s, double* v) {
  if (s.empty() || s.size() > 32) return false;
  char* end = nullptr;
  const double x = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(x) || !(x >= 0.0)) return false;
  *v = x;
  return true;
}

bool ParseNonNegative(const std::string& s, int* v) {
  if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos) return false;
  *v = std::atoi(s.c_str());
  return true;
}

// Returns an empty string on success, else the error message.
std::string ParseArgs(int argc, char** argv, Args* a) {
  std::map<std::string, std::string> kv;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "-h" || flag == "--help") return "help";
    static const char* known[] = {"--corpus", "--split", "--decoder", "--beam", "--model",
                                  "--limit", "--t-max", "--out", "--value-weight",
                                  "--turn-penalty", "--beam-prune", "--rollout",
                                  "--rollout-tau", "--rollout-width", "--leg-best",
                                  "--rollout-draft", "--rollout-rows", "--beam-draft"};
    if (std::find(std::begin(known), std::end(known), flag) == std::end(known)) {
      return "unknown argument '" + flag + "'";
    }
    if (i + 1 >= argc) return flag + " needs a value";
    if (kv.count(flag)) return flag + " given twice";
    kv[flag] = argv[++i];
  }
  for (const char* req : {"--corpus", "--split", "--decoder", "--out"}) {
    if (!kv.count(req)) return std::string(req) + " is required";
  }
  a->corpus = kv["--corpus"];
  a->split = kv["--split"];
  a->decoder = kv["--decoder"];
  a->out = kv["--out"];
  if (kv.count("--model")) a->model = kv["--model"];
  if (a->split != "val" && a->split != "train" && a->split != "all") {
    return "--split must be val, train or all, got '" + a->split + "'";
  }
  if (a->decoder != "greedy" && a->decoder != "beam") {
    return "--decoder must be greedy or beam, got '" + a->decoder + "'";
  }
  if (kv.count("--beam") && (!ParseNonNegative(kv["--beam"], &a->beam) || a->beam < 1)) {
    return "--beam must be an integer >= 1, got '" + kv["--beam"] + "'";
  }
  if (kv.count("--limit") && !ParseNonNegative(kv["--limit"], &a->limit)) {
    return "--limit must be an integer >= 0, got '" + kv["--limit"] + "'";
  }
  if (kv.count("--t-max") && (!ParseNonNegative(kv["--t-max"], &a->t_max) || a->t_max < 1)) {
    return "--t-max must be an integer >= 1, got '" + kv["--t-max"] + "'";
  }
  if (kv.count("--rollout-width") &&
      (!ParseNonNegative(kv["--rollout-width"], &a->rollout_width) || a->rollout_width < 1 || a->rollout_width > 6)) {
    return "--rollout-width must be an integer in [1, 6], got '" + kv["--rollout-width"] + "'";
  }
  if (kv.count("--rollout-draft")) {
    int d = 0;
    if (!ParseNonNegative(kv["--rollout-draft"], &d) || d > 64) {
      return "--rollout-draft must be an integer in [0, 64], got '" + kv["--rollout-draft"] + "'";
    }
    a->rollout_draft = d;
  }
  if (kv.count("--beam-draft") &&
      (!ParseNonNegative(kv["--beam-draft"], &a->beam_draft) || a->beam_draft > 64)) {
    return "--beam-draft must be an integer in [0, 64], got '" + kv["--beam-draft"] + "'";
  }
  if (kv.count("--rollout-rows") &&
      (!ParseNonNegative(kv["--rollout-rows"], &a->rollout_rows) || a->rollout_rows < 1 || a->rollout_rows > 64)) {
    return "--rollout-rows must be an integer in [1, 64], got '" + kv["--rollout-rows"] + "'";
  }
  const std::pair<const char*, std::optional<double>*> reals[] = {
      {"--value-weight", &a->value_weight}, {"--turn-penalty", &a->turn_penalty}, {"--beam-prune", &a->beam_prune},
      {"--rollout-tau", &a->rollout_tau}};
  for (const auto& [flag, dst] : reals) {
    if (!kv.count(flag)) continue;
    double x = 0.0;
    if (!ParseNonNegativeReal(kv[flag], &x)) {
      return std::string(flag) + " must be a finite number >= 0, got '" + kv[flag] + "'";
    }
    *dst = x;
  }
  const std::pair<const char*, std::optional<bool>*> bools[] = {{"--rollout", &a->rollout},
                                                                 {"--leg-best", &a->leg_best}};
  for (const auto& [flag, dst] : bools) {
    if (!kv.count(flag)) continue;
    if (kv[flag] != "true" && kv[flag] != "false") {
      return std::string(flag) + " must be true or false, got '" + kv[flag] + "'";
    }
    *dst = kv[flag] == "true";
  }
  if (a->out.empty() || a->corpus.empty()) return "--corpus and --out must not be empty";
  return "";
}

Json CellsJson(const std::vector<Cell>& path) {
  Json j = Json::array();
  for (const Cell& c : path) j.push_back({c[0], c[1], c[2]});
  return j;
}

int Fail(const std::string& msg) {
  std::fprintf(stderr, "pathformer_eval: error: %s\n", msg.c_str());
  return 1;
}

bool MakeDirs(const std::string& path) {
  std::string cur;
  for (std::size_t i = 0; i <= path.size(); ++i) {
    if (i == path.size() || path[i] == '/') {
      if (!cur.empty()) {
        struct stat st;
        if (stat(cur.c_str(), &st) != 0 && mkdir(cur.c_str(), 0755) != 0) return false;
      }
    }
    if (i < path.size()) cur += path[i];
  }
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

double Median(std::vector<double> v) {  // numpy.median
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  const std::string err = ParseArgs(argc, argv, &args);
  if (err == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (!err.empty()) {
    std::fprintf(stderr, "pathformer_eval: error: %s\n%s", err.c_str(), kUsage);
    return 2;
  }

  EvalCorpus corpus;
  Status s = LoadEvalCorpus(args.corpus, args.split, &corpus);
  if (!s.ok()) return Fail(s.ToString());
  if (args.limit > 0 && static_cast<int>(corpus.trajectories.size()) > args.limit) {
    corpus.trajectories.resize(args.limit);
  }
  if (corpus.trajectories.empty()) {
    return Fail("corpus " + args.corpus + " has no " + args.split + " trajectories");
  }

  OnnxPolicy::Config pc;
  // A beam's drafted rollouts run their passes as rows of one call: room for two per hypothesis.
  pc.max_batch = args.decoder == "beam" ? args.beam * std::max(2, args.rollout_width) : 1;
  pc.max_steps = args.t_max;
  pc.expected_lattice = corpus.lattice;  // the model must have been trained on the corpus's lattice
  std::unique_ptr<OnnxPolicy> policy;
  std::string model_name = args.model;
  if (!args.model.empty()) {
    s = OnnxPolicy::LoadFromFile(args.model, pc, &policy);
  } else {
    const EmbeddedBytes b = EmbeddedModelBytes();
    model_name = std::string("embedded:") + EmbeddedModelSource();
    s = OnnxPolicy::LoadFromBytes(b.data, b.size, pc, &policy);
  }
  if (!s.ok()) return Fail(s.ToString());

  LatticeDecoder::Config dc;
  dc.mode = args.decoder == "beam" ? LatticeDecoder::Mode::kBeam : LatticeDecoder::Mode::kGreedy;
  dc.beam = args.beam;
  if (args.t_max > 0) dc.t_max = args.t_max;
  dc.value_weight = args.value_weight;
  dc.turn_penalty = args.turn_penalty;
  dc.rollout = args.rollout;
  dc.rollout_tau = args.rollout_tau;
  if (args.rollout_width > 0) dc.rollout_width = args.rollout_width;
  dc.leg_best = args.leg_best;
  dc.beam_prune = args.beam_prune.value_or(0.0);
  if (args.rollout_draft) dc.rollout_speculative_draft = *args.rollout_draft;
  if (args.rollout_rows > 0) dc.rollout_draft_rows = args.rollout_rows;
  dc.beam_speculative_draft = args.beam_draft;
  LatticeDecoder decoder(policy.get(), dc);

  if (!MakeDirs(args.out)) return Fail("cannot create output directory " + args.out);
  std::ofstream pred_file(args.out + "/predictions.jsonl");
  if (!pred_file) return Fail("cannot write " + args.out + "/predictions.jsonl");

  std::vector<TrajectoryScore> scores;
  std::map<std::string, std::vector<TrajectoryScore>> by_density;
  std::vector<double> dt_ms, per_step_ms, dt60_ms;  // dt60: decodes of 50-70 steps, the bench's ~60
  double calls = 0.0, tokens = 0.0;  // policy calls and step tokens fed, all requests
  const auto t0 = std::chrono::steady_clock::now();
  DecodeRequest req;
  DecodeResult res;
  for (const CorpusTrajectory& t : corpus.trajectories) {
    req.free = &corpus.free[t.scene];
    req.start = t.start;
    req.waypoints.clear();
    req.phases.clear();
    for (const CorpusWaypoint& w : t.waypoints) {
      req.waypoints.push_back(w.cell);
      req.phases.push_back(PhaseId(w.phase));
      if (req.phases.back() < 0) return Fail("trajectory " + t.id.dump() + ": unknown phase '" + w.phase + "'");
    }
    req.task = TaskId(t.task);
    if (req.task < 0) return Fail("trajectory " + t.id.dump() + ": unknown task '" + t.task + "'");
    const std::int64_t tokens_before = policy->tokens_fed();
    s = decoder.Decode(req, &res);
    tokens += static_cast<double>(policy->tokens_fed() - tokens_before);
    if (!s.ok()) return Fail("trajectory " + t.id.dump() + ": " + s.ToString());
    const TrajectoryScore sc = ScoreTrajectory(t.start, req.waypoints, res.path, t.path, req.free,
                                               corpus.lattice);
    scores.push_back(sc);
    auto d = corpus.density.find(t.scene);
    by_density[d == corpus.density.end() ? "unknown" : d->second].push_back(sc);
    dt_ms.push_back(res.wall_ms);
    if (res.path.size() >= 50 && res.path.size() <= 70) dt60_ms.push_back(res.wall_ms);
    calls += res.steps;
    per_step_ms.push_back(res.wall_ms / std::max<std::size_t>(1, res.path.size()));
    Json line;
    line["id"] = t.id;
    line["scene"] = t.scene;
    line["pred"] = CellsJson(res.path);
    line["gt"] = CellsJson(t.path);
    line["success"] = sc.success;
    line["terminated"] = res.terminated;
    pred_file << line.dump() << "\n";
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  pred_file.close();
  if (!pred_file) return Fail("writing " + args.out + "/predictions.jsonl failed");

  double step_sum = 0.0;
  for (double v : per_step_ms) step_sum += v;
  Json m;
  m["n"] = scores.size();
  m["split"] = args.split;
  m["decoder"] = args.decoder;
  m["beam"] = args.decoder == "beam" ? args.beam : 1;
  m["decode_config"] = {{"beam", args.beam},
                        {"alpha", policy->info().decode.alpha},
                        {"beta", policy->info().decode.beta},
                        {"t_max", decoder.t_max()},
                        {"use_mask", true},
                        // the beam's weights, as pathformer eval records them (greedy ignores
                        // them: its decoder reports 0, so the model's defaults are written)
                        {"value_weight", args.decoder == "beam" ? decoder.value_weight()
                                                                 : policy->info().decode.value_weight},
                        {"turn_penalty", args.decoder == "beam" ? decoder.turn_penalty()
                                                                 : policy->info().decode.turn_penalty},
                        {"select", decoder.select() == BeamSelect::kShortest ? "shortest" : "score"},
                        {"merge", decoder.merge()},
                        {"leg_stop", decoder.leg_stop()},
                        {"closed", decoder.closed()},
                        {"rollout", decoder.rollout()},
                        {"rollout_tau", decoder.rollout() ? decoder.rollout_tau() : 0.0},
                        {"rollout_width", decoder.rollout() ? decoder.rollout_width() : 1},
                        {"leg_best", decoder.leg_best()},
                        {"rollout_draft", decoder.rollout() ? dc.rollout_speculative_draft : 0},
                        {"prune", args.decoder == "beam" ? dc.beam_prune : 0.0},
                        {"beam_draft", args.decoder == "beam" && !decoder.rollout() ? dc.beam_speculative_draft : 0}};
  m["model_path"] = model_name;
  m["corpus"] = args.corpus;
  m["corpus_seed"] = corpus.manifest.contains("seed") ? corpus.manifest["seed"] : nlohmann::json(nullptr);
  m["model"] = AggregateScores(scores);
  Json dens = Json::object();
  for (const auto& [k, v] : by_density) dens[k] = AggregateScores(v);
  m["model_by_density"] = dens;
  m["timing"] = {{"wall_s", wall_s},
                 {"workers", 1},
                 {"per_trajectory_ms_p50", Median(dt_ms)},
                 {"steps_50_70_ms_p50", Median(dt60_ms)},
                 {"steps_50_70_n", dt60_ms.size()},
                 {"policy_calls_mean", calls / static_cast<double>(dt_ms.size())},
                 {"policy_tokens_mean", tokens / static_cast<double>(dt_ms.size())},
                 {"per_step_ms_mean", step_sum / per_step_ms.size()}};
  m["runtime"] = "cpp";
  std::ofstream mf(args.out + "/metrics.json");
  mf << m.dump(2) << "\n";
  if (!mf) return Fail("writing " + args.out + "/metrics.json failed");
  std::printf("%s\n", Json(m["model"]).dump().c_str());
  return 0;
}
