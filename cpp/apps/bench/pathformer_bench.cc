// pathformer_bench: one-core latency and success benchmark of the runtime on the same scenes and
// requests, against two peers (exact A* on the lattice, OMPL RRTConnect in joint space). Prints
// ONE JSON object on stdout; progress and errors go to stderr.
//
//   pathformer_bench [--corpus DIR | --n N] [--seed S] [--model PATH] [--requests N] [--quick]
//                    [--python PATH] [--frames N] [--ompl-time-limit S] [--cpu K] [--beam B] [--beam-prune X]
//
// Requests: the corpus's first N whose start (IK from home) and waypoint IK solutions are
// collision free for the arm (the corpus's free cells only guarantee the TCP's clearance).
// Measured per request: greedy and beam-5 decodes (per trajectory and per step, by length
// class of the expert path; beam 5 also speculative, pruned and both, against the exact beam), IK per waypoint of the expert path, FCL over each successful plan's
// timed trajectory, the full plan (MotionPlanner: decode -> IK -> timing -> collision, A*
// fallback, joint-space last resort), A* through the waypoints, OMPL RRTConnect between the IK solutions of
// the start and waypoints. Also the KV-cache step cost at t = 10 vs t = 100 and the depth-frame
// integration time (640x480, 1280x720).
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "bench_args.h"
#include "bench_auth.h"
#include "bench_collision.h"
#include "bench_decoders.h"
#include "bench_full_plan.h"
#include "bench_micro.h"
#include "bench_ort_options.h"
#include "bench_peers.h"
#include "bench_perception.h"
#include "bench_runtime.h"
#include "bench_selection.h"
#include "bench_stats.h"
#include "bench_workload.h"
#include "pathformer/policy/embedded_model.h"

#ifndef PATHFORMER_SOURCE_DIR
#define PATHFORMER_SOURCE_DIR "."
#endif

namespace {

using namespace pathformer;
using namespace pathformer::bench;

constexpr int kShortMaxSteps = 30;  // length classes: expert path <= 30 steps is "short"
constexpr int kKvSteps = 101;       // t = 0 .. 100

int Fail(const std::string& msg) {
  std::fprintf(stderr, "pathformer_bench: error: %s\n", msg.c_str());
  return 1;
}

void Progress(const std::string& msg) { std::fprintf(stderr, "pathformer_bench: %s\n", msg.c_str()); }

Json LoadJson(const std::array<double, 3>& l) { return Json::array({l[0], l[1], l[2]}); }

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "perception") return RunPerceptionBench(argc - 1, argv + 1);
  Args args;
  const std::string err = ParseArgs(argc, argv, &args);
  if (err == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (!err.empty()) {
    std::fprintf(stderr, "pathformer_bench: error: %s\n%s", err.c_str(), kUsage);
    return 2;
  }
  if (!args.model.empty() && access(args.model.c_str(), R_OK) != 0) {
    return Fail("--model " + args.model + " is not a readable file");
  }
  const Stopwatch total;
  const std::array<double, 3> load_start = LoadAverage();

  // Pinned first: the corpus generator child runs on the same core, and so does everything the
  // process starts later (ORT creates no pool threads with one intra-op thread).
  int cpu = -1;
  if (Status ps = PinToOneCore(args.cpu, &cpu); !ps.ok()) return Fail(ps.ToString());

  // 1. Workload.
  TempDir tmp;
  std::string corpus_dir = args.corpus;
  if (corpus_dir.empty()) {
    Status s = tmp.Create("pathformer_bench_");
    if (!s.ok()) return Fail(s.ToString());
    corpus_dir = tmp.path();
    Progress("generating a corpus of " + std::to_string(args.n) + " trajectories (seed " +
             std::to_string(args.seed) + ") in " + corpus_dir);
    s = GenerateCorpus(args.python, PATHFORMER_SOURCE_DIR, args.n, args.seed, corpus_dir);
    if (!s.ok()) return Fail(s.ToString());
  }
  Workload w;
  Status s = LoadWorkload(corpus_dir, &w);
  if (!s.ok()) return Fail(s.ToString());
  const LatticeSpec& L = w.corpus.lattice;
  const int n_req = std::min<int>(args.requests, static_cast<int>(w.corpus.trajectories.size()));

  // 2. The runtime's components, configured as pathformer_rt does (defaults), and their
  // side-by-side variants (bench_runtime.h).
  BenchRuntime rt;
  if (!(s = BuildRuntime(args, w, &rt)).ok()) return Fail(s.message());

  auto make_request = [&](int i, DecodeRequest* d) {
    const LatticeRequest lr = ToLatticeRequest(w, i);
    d->free = &w.corpus.free[w.corpus.trajectories[i].scene];
    d->start = lr.start;
    d->waypoints = lr.waypoints;
    d->phases = lr.phases;
    d->task = lr.task;
  };

  // Warm-up (ORT's first runs allocate and pick kernels): not measured.
  {
    DecodeRequest d;
    make_request(0, &d);
    DecodeResult r;
    if (!(s = rt.greedy->Decode(d, &r)).ok()) return Fail("warm-up decode: " + s.ToString());
    if (!(s = rt.beam->Decode(d, &r)).ok()) return Fail("warm-up decode: " + s.ToString());
  }

  // 3. Request selection: arm-feasible requests only (bench_selection.h).
  std::vector<Selected> selected;
  std::map<std::string, int> skipped;
  if (!(s = SelectRequests(w, n_req, rt.ik.get(), rt.planner->config().tcp_tolerance_m, rt.q_home, rt.checker.get(),
                           rt.checker_unsliced.get(), &selected, &skipped)).ok()) {
    return Fail(s.ToString());
  }
  if (selected.empty()) return Fail("no request of the corpus has a collision-free start and waypoints");
  const int n_bench = static_cast<int>(selected.size());
  const int considered = selected.back().index + 1;
  if (static_cast<int>(selected.size()) < n_req) {
    Progress("only " + std::to_string(selected.size()) + " of " + std::to_string(w.corpus.trajectories.size()) +
             " corpus requests are arm-feasible (use a larger --n)");
  }

  // 4. Per request, in this order: the decoders (model alone), A*, IK, the full plans, OMPL.
  Progress("benchmarking " + std::to_string(selected.size()) + " requests on core " + std::to_string(cpu));
  // Occupied lattice cells per scene (the cost-growth clutter measure).
  std::vector<int> clutter;
  for (const auto& tree : w.trees) clutter.push_back(static_cast<int>(tree->getNumLeafNodes()));
  std::FILE* plan_log = nullptr;
  if (!args.plan_log.empty() && (plan_log = std::fopen(args.plan_log.c_str(), "w")) == nullptr) {
    return Fail("--plan-log " + args.plan_log + " cannot be written");
  }
  DecoderComparison decoders;
  PeerComparison peers;
  FullPlanMeasurement full_plan;
  PlanCollisionCheck collision;
  int n_short = 0, n_val = 0;
  int current_scene = -1;
  for (const Selected& sel : selected) {
    const int i = sel.index;
    const CorpusTrajectory& t = w.corpus.trajectories[i];
    if (t.scene != current_scene) {
      if (!(s = rt.checker->SetEnvironment(w.trees[t.scene], w.T_base_map)).ok()) return Fail(s.ToString());
      if (!(s = rt.checker_unsliced->SetEnvironment(w.trees[t.scene], w.T_base_map)).ok()) return Fail(s.ToString());
      current_scene = t.scene;
    }
    const bool is_short = static_cast<int>(t.path.size()) <= kShortMaxSteps;
    n_short += is_short ? 1 : 0;
    n_val += t.split == "val" ? 1 : 0;
    DecodeRequest d;
    make_request(i, &d);
    DecodeResult g, b;
    bool g_ok = false, b_ok = false;
    if (!(s = decoders.Measure(rt, L, d, is_short, t.id.dump(), &g, &b, &g_ok, &b_ok)).ok()) return Fail(s.message());
    peers.MeasureAStar(rt, d, g, g_ok, b, b_ok);
    full_plan.MeasureIk(rt, L, t, sel.q_start);
    OursOutcome ours;
    full_plan.Measure(rt, w, sel, &collision, &ours.planned, &ours.plan_ms);
    ours.plan = &full_plan.last_plan();
    ours.unsmoothed = full_plan.last_unsmoothed();
    ours.shortest = full_plan.last_shortest();
    ours.expert_steps = static_cast<int>(t.path.size());
    ours.clutter_cells = clutter[t.scene];
    if (!(s = peers.MeasureOmpl(rt, sel, t.id.dump(), ours, plan_log)).ok()) return Fail(s.message());
  }

  if (plan_log != nullptr) std::fclose(plan_log);

  // 5. KV cache: the policy alone, steps t = 0..100 of one episode (batch 1 = greedy, 5 = beam).
  Progress("KV-cache step timing");
  KvTimings kv_timings;
  {
    std::vector<int> indices;
    for (const Selected& sel : selected) indices.push_back(sel.index);
    if (!(s = TimeKvCache(rt.policy.get(), w, indices, args.beam, args.kv_reps, kKvSteps, &kv_timings)).ok()) {
      return Fail("KV loop: " + s.ToString());
    }
  }

  // 5b. ONNX Runtime session options on the same graph, side by side.
  Progress("ONNX Runtime options");
  Json ort_options;
  {
    std::string bytes;
    if (args.model.empty()) {
      const EmbeddedBytes b = EmbeddedModelBytes();
      bytes.assign(reinterpret_cast<const char*>(b.data), b.size);
    } else {
      std::ifstream in(args.model, std::ios::binary);
      bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    if (!(s = OrtOptionsJson(bytes, args.ort_compare_model, rt.pc, w, 10 * args.kv_reps, &ort_options)).ok()) {
      return Fail("ORT options: " + s.ToString());
    }
  }

  // 6. Perception.
  Progress("depth integration");
  Json perception;
  if (!(s = PerceptionJson(args.frames, L, &perception)).ok()) return Fail(s.message());

  // 7. Report.
  const PolicyModelInfo& info = rt.policy->info();
  Json out;
  out["benchmark"] = "pathformer_bench";
  {
    std::string cmd;
    for (int i = 0; i < argc; ++i) cmd += (i ? " " : "") + std::string(argv[i]);
    out["command"] = cmd;
  }
  out["machine"] = {{"pinned_cpu", cpu},
                    {"ort_intra_op_threads", rt.pc.intra_op_threads},
                    {"collision_broad_phase", args.broad_phase},
                    {"loadavg_start", LoadJson(load_start)},
                    {"loadavg_end", LoadJson(LoadAverage())},
                    {"note", "wall times on a shared core include time waiting for it; *_cpu_ms are thread CPU time"}};
  out["model"] = {{"source", rt.model_source},
                  {"n_layers", info.n_layers},
                  {"d_model", info.d_model},
                  {"n_heads", info.n_heads},
                  {"n_prefix", info.n_prefix},
                  {"t_max", rt.greedy->t_max()},
                  {"beam", rt.beam->beam()}};
  out["workload"] = {{"corpus", args.corpus.empty() ? "generated" : args.corpus},
                     {"generator", args.corpus.empty() ? Json{{"n", args.n}, {"seed", args.seed}} : Json(nullptr)},
                     {"trajectories", w.corpus.trajectories.size()},
                     {"scenes", w.corpus.free.size()},
                     {"requests", n_bench},
                     {"requests_val_split", n_val},
                     {"short_requests", n_short},
                     {"long_requests", n_bench - n_short},
                     {"length_class", "by the expert path: short <= 30 steps < long"},
                     {"requests_asked", n_req},
                     {"corpus_requests_considered", considered},
                     {"skipped_not_arm_feasible", skipped},
                     {"selection", "start (IK from home) and waypoint IK solutions (chained) collision free"}};
  out["decode"] = decoders.ToJson(rt, args, kv_timings);
  out["decode"]["ort_options"] = ort_options;
  out["ik"] = full_plan.IkJson();
  out["collision"] = collision.ToJson();
  out["full_plan"] = full_plan.ToJson(rt, n_bench);
  out["perception"] = perception;
  out["peers"] = peers.ToJson(rt, args, decoders, full_plan, n_bench);
  out["auth"] = AuthBenchJson(1000, 30);  // sign / verify of a joint command (bench_auth.h)
  out["wall_s"] = Round(total.WallMs() / 1e3);

  std::cout << out.dump(2) << std::endl;
  return 0;
}
