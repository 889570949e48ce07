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
#include <cstdlib>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bench_args.h"
#include "bench_auth.h"
#include "bench_perception.h"
#include "bench_stats.h"
#include "bench_workload.h"
#include "ompl_peer.h"
#include "pathformer/collision/collision_checker.h"
#include "pathformer/kinematics/ik_solver.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/perception/integration_benchmark.h"
#include "pathformer/planning/astar.h"
#include "pathformer/planning/lattice_decoder.h"
#include "pathformer/planning/motion_planner.h"
#include "pathformer/planning/path_metrics.h"
#include "pathformer/planning/planner.h"
#include "pathformer/policy/embedded_model.h"
#include "pathformer/policy/onnx_policy.h"
#include "pathformer/trajectory/trajectory_timer.h"

#ifndef PATHFORMER_OMPL_VERSION
#define PATHFORMER_OMPL_VERSION "?"
#endif
#ifndef PATHFORMER_SOURCE_DIR
#define PATHFORMER_SOURCE_DIR "."
#endif

namespace {

using namespace pathformer;
using namespace pathformer::bench;

constexpr int kShortMaxSteps = 30;  // length classes: expert path <= 30 steps is "short"
constexpr int kRetryBeamWidth = 5;  // the runtime's retry beam (planning.retry_beam_width)
constexpr int kKvSteps = 101;       // t = 0 .. 100

// True when a lattice path passes through a cell twice within one leg (a run of one phase): a
// loop the arm would drive. (Legs may share cells: a pick rises along the cells it came down.)
bool HasCycleWithinLeg(const std::vector<Cell>& path, const std::vector<int>& phases) {
  std::vector<Cell> leg;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (i > 0 && i < phases.size() && phases[i] != phases[i - 1]) leg.clear();
    if (std::find(leg.begin(), leg.end(), path[i]) != leg.end()) return true;
    leg.push_back(path[i]);
  }
  return false;
}

int Fail(const std::string& msg) {
  std::fprintf(stderr, "pathformer_bench: error: %s\n", msg.c_str());
  return 1;
}

void Progress(const std::string& msg) { std::fprintf(stderr, "pathformer_bench: %s\n", msg.c_str()); }

Json LoadJson(const std::array<double, 3>& l) { return Json::array({l[0], l[1], l[2]}); }

// Samples of one decoder, by length class.
struct DecodeSamples {
  std::vector<double> traj_ms[3], traj_cpu_ms[3], step_ms[3];  // [all, short, long]
  std::vector<double> overhead_us_per_step, step_t10_ms, step_t100_ms;
  std::vector<double> traj_ms_60;  // decoded paths of 50..70 moves (the "60-step path")
  int success = 0, n = 0, terminated = 0;
  long steps = 0, moves = 0;

  void Add(const DecodeResult& r, bool ok, bool is_short, double cpu_ms) {
    const int len = static_cast<int>(r.path.size());
    if (len >= 50 && len <= 70) traj_ms_60.push_back(r.wall_ms);
    moves += len;
    for (int c : {0, is_short ? 1 : 2}) {
      traj_ms[c].push_back(r.wall_ms);
      traj_cpu_ms[c].push_back(cpu_ms);
      step_ms[c].insert(step_ms[c].end(), r.step_ms.begin(), r.step_ms.end());
    }
    if (r.steps > 0) overhead_us_per_step.push_back(1e3 * (r.wall_ms - r.policy_ms) / r.steps);
    if (r.step_ms.size() > 10) step_t10_ms.push_back(r.step_ms[10]);
    if (r.step_ms.size() > 100) step_t100_ms.push_back(r.step_ms[100]);
    success += ok ? 1 : 0;
    terminated += r.terminated ? 1 : 0;
    steps += r.steps;
    ++n;
  }

  Json ToJson() const {
    Json j;
    j["success_rate"] = Rate(success, n);
    j["terminated_rate"] = Rate(terminated, n);
    j["steps_mean"] = Round(n > 0 ? static_cast<double>(steps) / n : 0.0);
    j["moves_mean"] = Round(n > 0 ? static_cast<double>(moves) / n : 0.0);
    j["trajectory_ms_50_to_70_moves"] = Summary(traj_ms_60);
    const char* names[3] = {"all", "short", "long"};
    for (int c = 0; c < 3; ++c) {
      j["trajectory_ms"][names[c]] = Summary(traj_ms[c]);
    }
    j["trajectory_cpu_ms"]["all"] = Summary(traj_cpu_ms[0]);
    for (int c = 0; c < 3; ++c) j["step_ms"][names[c]] = Summary(step_ms[c]);
    j["step_ms_at_t10"] = Summary(step_t10_ms);
    j["step_ms_at_t100"] = Summary(step_t100_ms);
    j["decoder_overhead_us_per_step"] = Summary(overhead_us_per_step);
    return j;
  }
};

double P50(const std::vector<double>& v) { return Percentile(v, 50.0); }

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


  // 2. The runtime's components, configured as pathformer_rt does (defaults).
  RobotModel model;
  if (!(s = RobotModel::Load(PATHFORMER_DEFAULT_URDF, &model)).ok()) return Fail(s.ToString());
  IkSolver ik(model);
  std::unique_ptr<CollisionChecker> checker;
  CollisionChecker::Config cc;
  cc.octree_broad_phase = args.broad_phase;
  if (!(s = CollisionChecker::Create(cc, &checker)).ok()) return Fail(s.ToString());
  // The same model without the sliced broad phase: the side-by-side reference of the collision
  // section (same verdicts expected).
  std::unique_ptr<CollisionChecker> checker_unsliced;
  CollisionChecker::Config ccu = cc;
  ccu.octree_slices = false;
  if (!(s = CollisionChecker::Create(ccu, &checker_unsliced)).ok()) return Fail(s.ToString());
  std::unique_ptr<TrajectoryTimer> timer;
  if (!(s = TrajectoryTimer::Create(TrajectoryTimer::Config(), &timer)).ok()) return Fail(s.ToString());

  OnnxPolicy::Config pc;
  pc.intra_op_threads = 1;
  pc.max_batch = std::max(args.beam, kRetryBeamWidth);
  pc.expected_lattice = L;
  const int draft = args.draft > 0 ? args.draft : LatticeDecoder::Config().speculative_draft;
  pc.max_tokens_per_step = std::max(pc.max_tokens_per_step, draft + 1);
  // Cold: every decode encodes its scene prefix (the headline figures). A second policy keeps
  // the runtime's scene-prefix cache for the warm figures (the same map as the previous plan).
  pc.cache_scene_prefix = false;
  OnnxPolicy::Config warm_pc = pc;
  warm_pc.cache_scene_prefix = true;
  std::unique_ptr<OnnxPolicy> policy, warm_policy;
  std::string model_source = args.model;
  if (!args.model.empty()) {
    s = OnnxPolicy::LoadFromFile(args.model, pc, &policy);
    if (s.ok()) s = OnnxPolicy::LoadFromFile(args.model, warm_pc, &warm_policy);
  } else {
    const EmbeddedBytes b = EmbeddedModelBytes();
    model_source = std::string("embedded:") + EmbeddedModelSource();
    s = OnnxPolicy::LoadFromBytes(b.data, b.size, pc, &policy);
    if (s.ok()) s = OnnxPolicy::LoadFromBytes(b.data, b.size, warm_pc, &warm_policy);
  }
  if (!s.ok()) return Fail("model " + model_source + ": " + s.ToString());

  LatticeDecoder::Config gc;
  gc.mode = LatticeDecoder::Mode::kGreedy;
  gc.record_step_times = true;
  gc.speculative_draft = 0;  // one token per policy call
  LatticeDecoder greedy(policy.get(), gc);
  LatticeDecoder::Config sc = gc;
  sc.speculative_draft = draft;  // the runtime's default unless --draft
  LatticeDecoder greedy_spec(policy.get(), sc);
  LatticeDecoder::Config ssc = sc;  // the previous draft: straight runs
  ssc.draft_source = LatticeDecoder::Config::DraftSource::kStraight;
  LatticeDecoder greedy_spec_straight(policy.get(), ssc);
  LatticeDecoder::Config bc;
  bc.mode = LatticeDecoder::Mode::kBeam;
  bc.beam = args.beam;
  bc.record_step_times = true;
  // The one-token beam with the value head (its speculative and pruned variants below are the
  // runtime's retry family, which keeps the head); the exported default's rollout beam (the
  // model-alone D1 decoder) is timed beside it.
  LatticeDecoder::Config brc = bc;
  bc.rollout = false;
  LatticeDecoder beam(policy.get(), bc);
  LatticeDecoder beam_rollout(policy.get(), brc);
  // Beam variants against the exact one-token beam: speculative (exact), pruned, both.
  LatticeDecoder::Config bsc = bc;
  bsc.beam_speculative_draft = draft;
  LatticeDecoder beam_spec(policy.get(), bsc);
  LatticeDecoder::Config bpc = bc;
  bpc.beam_prune = args.beam_prune;
  LatticeDecoder beam_pruned(policy.get(), bpc);
  LatticeDecoder::Config bpsc = bpc;
  bpsc.beam_speculative_draft = bsc.beam_speculative_draft;
  LatticeDecoder beam_pruned_spec(policy.get(), bpsc);
  LatticeDecoder::Config bpsoc = bpsc;  // the same without the closed set: its cost side by side
  bpsoc.closed = false;
  LatticeDecoder beam_pruned_spec_open(policy.get(), bpsoc);
  LatticeDecoder::Config bpsfc = bpsc;  // the full draft every call, side by side
  bpsfc.beam_adaptive_draft = false;
  LatticeDecoder beam_pruned_spec_fixed(policy.get(), bpsfc);
  // The runtime's: speculative greedy, no step timing.
  LatticeDecoder::Config plan_dc = RuntimeDecoderConfig(LatticeDecoder::Mode::kGreedy);
  plan_dc.speculative_draft = draft;
  LatticeDecoder plan_decoder(policy.get(), plan_dc);
  LatticeDecoder warm_decoder(warm_policy.get(), plan_dc);
  // The runtime's retry after a failed greedy decode (pathformer_rt planning.retry_beam_width).
  LatticeDecoder plan_retry(policy.get(), RetryBeamConfig(kRetryBeamWidth));
  LatticeDecoder warm_retry(warm_policy.get(), RetryBeamConfig(kRetryBeamWidth));
  AStarPlanner astar(L);
  AStarPlanner plan_astar(L);
  MotionPlanner planner(L, &plan_decoder, &plan_astar, &ik, checker.get(), timer.get(), MotionPlanner::Config());
  // The same pipeline without the model (A* lattice paths): what IK + collision + timing cost.
  MotionPlanner astar_planner(L, nullptr, &plan_astar, &ik, checker.get(), timer.get(), MotionPlanner::Config());
  MotionPlanner warm_planner(L, &warm_decoder, &plan_astar, &ik, checker.get(), timer.get(), MotionPlanner::Config());
  planner.SetRetryDecoder(&plan_retry);
  warm_planner.SetRetryDecoder(&warm_retry);
  // The same planner with beams that do not stop at a dead end (they decode their way back to
  // t_max): what LatticeDecoder::Config::stop_at_dead_end buys, side by side.
  LatticeDecoder::Config retry_loop_cfg = RetryBeamConfig(kRetryBeamWidth);
  retry_loop_cfg.stop_at_dead_end = false;
  LatticeDecoder plan_retry_loop(policy.get(), retry_loop_cfg);
  MotionPlanner loop_planner(L, &plan_decoder, &plan_astar, &ik, checker.get(), timer.get(), MotionPlanner::Config());
  loop_planner.SetRetryDecoder(&plan_retry_loop);
  // The same planner with the detour retry (PlanLatticeOptions::detour_ratio 1.2: a successful
  // greedy detour decoded again by the retry beam, the shorter path kept).
  MotionPlanner::Config detour_cfg;
  detour_cfg.lattice.detour_ratio = 1.2;
  MotionPlanner detour_planner(L, &plan_decoder, &plan_astar, &ik, checker.get(), timer.get(), detour_cfg);
  detour_planner.SetRetryDecoder(&plan_retry);
  OmplPeer::Config oc;
  oc.time_limit_s = args.ompl_time_limit_s;
  oc.max_joint_step_rad = checker->config().max_joint_step_rad;
  std::unique_ptr<OmplPeer> ompl;
  if (!(s = OmplPeer::Create(model, checker.get(), oc, &ompl)).ok()) return Fail(s.ToString());
  // The runtime's last resort (as the daemon sets it up), after the peer seeded OMPL's RNG.
  std::unique_ptr<JointSpacePlanner> joint;
  if (!(s = JointSpacePlanner::Create(model, checker.get(), L, JointSpacePlanner::Config(), &joint)).ok()) {
    return Fail(s.ToString());
  }
  // Its TCP region: the union of the scenes' free masks (a subset of Omega; the corpus holds no
  // Omega of its own).
  std::vector<uint8_t> tcp_region(L.num_cells(), 0);
  for (const std::vector<uint8_t>& f : w.corpus.free) {
    for (std::size_t c = 0; c < f.size() && c < tcp_region.size(); ++c) tcp_region[c] |= f[c];
  }
  planner.SetJointFallback(joint.get(), &tcp_region);
  warm_planner.SetJointFallback(joint.get(), &tcp_region);
  loop_planner.SetJointFallback(joint.get(), &tcp_region);
  detour_planner.SetJointFallback(joint.get(), &tcp_region);
  astar_planner.SetJointFallback(joint.get(), &tcp_region);

  // The arm's home (the twin's default): TCP at (0.2, 0, 0.2) m, tool down. Start states are
  // solved from it, as a robot coming from home would be.
  Vector6d q_home;
  if (!(s = ik.SolveToolDown({0.2, 0.0, 0.2}, Vector6d::Zero(), &q_home)).ok()) return Fail("home IK: " + s.ToString());

  auto make_request = [&](int i, DecodeRequest* d) {
    const LatticeRequest lr = ToLatticeRequest(w, i);
    d->free = &w.corpus.free[w.corpus.trajectories[i].scene];
    d->start = lr.start;
    d->waypoints = lr.waypoints;
    d->phases = lr.phases;
    d->task = lr.task;
  };
  auto centre = [&](const Cell& c) -> Eigen::Vector3d {
    return L.resolution_m * Eigen::Vector3d(c[0], c[1], c[2]);
  };

  // Warm-up (ORT's first runs allocate and pick kernels): not measured.
  {
    DecodeRequest d;
    make_request(0, &d);
    DecodeResult r;
    if (!(s = greedy.Decode(d, &r)).ok()) return Fail("warm-up decode: " + s.ToString());
    if (!(s = beam.Decode(d, &r)).ok()) return Fail("warm-up decode: " + s.ToString());
  }

  // 3. Request selection. The corpus's free cells know the TCP's clearance only, so a start or
  // waypoint can put the arm's body into a tall object; no planner can solve such a request
  // (OMPL reports an invalid start/goal), and counting it would measure the corpus, not the
  // planners. A request is benchmarked when the IK solutions of its start (from home) and of its
  // waypoints (chained) are collision free; the others are skipped and counted.
  struct Selected {
    int index;
    Vector6d q_start;
    std::vector<Vector6d> q_chain;  // start, then one per waypoint (OMPL's queries)
    double goal_ik_ms;
  };
  std::vector<Selected> selected;
  std::map<std::string, int> skipped;
  {
    int scene = -1;
    for (int i = 0; i < static_cast<int>(w.corpus.trajectories.size()) && static_cast<int>(selected.size()) < n_req; ++i) {
      const CorpusTrajectory& t = w.corpus.trajectories[i];
      if (t.scene != scene) {
        if (!(s = checker->SetEnvironment(w.trees[t.scene], w.T_base_map)).ok()) return Fail(s.ToString());
        if (!(s = checker_unsliced->SetEnvironment(w.trees[t.scene], w.T_base_map)).ok()) return Fail(s.ToString());
        scene = t.scene;
      }
      Selected sel{i, Vector6d::Zero(), {}, 0.0};
      IkSolver::Report rep;
      s = ik.SolveToolDown(centre(t.start), q_home, &sel.q_start, &rep);
      if (!s.ok() || rep.pos_err_m > planner.config().tcp_tolerance_m) {
        ++skipped["start_no_ik"];
        continue;
      }
      if (checker->InCollision(sel.q_start)) {
        ++skipped["start_arm_in_collision"];
        continue;
      }
      sel.q_chain.push_back(sel.q_start);
      const char* why = nullptr;
      Stopwatch sw;
      for (const Waypoint& wp : w.requests[i].waypoints) {
        Vector6d q;
        s = ik.SolveToolDown(centre(wp.cell), sel.q_chain.back(), &q, &rep);
        if (!s.ok() || rep.pos_err_m > planner.config().tcp_tolerance_m) {
          why = "waypoint_no_ik";
          break;
        }
        if (checker->InCollision(q)) {
          why = "waypoint_arm_in_collision";
          break;
        }
        sel.q_chain.push_back(q);
      }
      sel.goal_ik_ms = sw.WallMs();
      if (why != nullptr) {
        ++skipped[why];
        continue;
      }
      selected.push_back(std::move(sel));
    }
  }
  if (selected.empty()) return Fail("no request of the corpus has a collision-free start and waypoints");
  const int n_bench = static_cast<int>(selected.size());
  const int considered = selected.back().index + 1;
  if (static_cast<int>(selected.size()) < n_req) {
    Progress("only " + std::to_string(selected.size()) + " of " + std::to_string(w.corpus.trajectories.size()) +
             " corpus requests are arm-feasible (use a larger --n)");
  }

  // 4. Per request.
  Progress("benchmarking " + std::to_string(selected.size()) + " requests on core " + std::to_string(cpu));
  DecodeSamples g_samples, gs_samples, gss_samples, b_samples, bs_samples, bp_samples, bps_samples, bpso_samples;
  DecodeSamples br_samples;  // the rollout beam (the exported default)
  long br_rollout_calls = 0;
  long br_leg_restarts = 0;
  DecodeSamples bpsf_samples;
  int bs_same = 0, bp_same = 0, bps_same = 0;  // beam variants: paths identical to the exact beam
  int bpso_same = 0, bpsf_same = 0;
  int spec_same_path = 0;  // speculative greedy paths identical to one-token greedy
  int spec_straight_same_path = 0;
  std::vector<double> astar_ms, astar_len_ratio_greedy, astar_len_ratio_beam;
  int astar_ok = 0;
  std::vector<double> ik_ms;
  int ik_ok = 0, ik_n = 0;
  std::vector<double> check_ms, check_configs;
  std::vector<double> check_unsliced_ms;
  int check_unsliced_mismatch = 0;  // must stay 0: the slices are exact
  std::vector<std::array<int, 3>> seg_results;
  int plans_failing_check = 0;  // must stay 0
  int polyline_collides = 0;     // the waypoint polyline touches something the executed spline misses
  std::vector<double> plan_ms, plan_cpu_ms, plan_ok_ms, plan_decode_ms, plan_astar_ms, plan_ik_ms,
      plan_collision_ms, plan_timing_ms;
  int plan_ok = 0, plan_model_ok = 0, plan_fallback = 0, plan_ok_by_model = 0;
  int plan_retry_n = 0, plan_retry_ok = 0;
  std::vector<double> plan_max_dev, plan_configs, plan_repairs;  // spline deviation from the checked polyline, rad
  int plan_segments = 0, plan_joint_segments = 0, plan_joint_plans = 0;
  std::vector<double> plan_joint_ms;
  std::vector<double> warm_decode_ms, warm_decode_60_ms, warm_plan_ms;
  std::vector<double> loop_plan_ms, loop_decode_ms, plan_all_decode_ms;
  int loop_plan_ok = 0, loop_fallback = 0, loop_cycles = 0, plan_cycles = 0;
  // Detour retry: lattice cells of the plans over the A* plan's (all three successful and without
  // joint-space segments, which replace lattice cells), without and with it.
  std::vector<double> dt_plan_ms, cells_over_astar, dt_cells_over_astar;
  int plan_detour = 0, plan_detour_kept = 0, dt_plan_ok = 0, dt_joint = 0;
  std::size_t plan_cells_i = 0, dt_cells_i = 0;
  int warm_reused = 0, warm_plan_ok = 0;
  std::map<std::string, int> plan_failures;
  std::vector<double> aplan_ms;
  int aplan_ok = 0;
  std::vector<double> ompl_ms, ompl_cpu_ms, ompl_ok_ms, goal_ik_ms;
  int ompl_ok = 0, ompl_segments = 0;
  std::map<std::string, int> ompl_failures;
  std::vector<double> paired_ours_ms, paired_ompl_ms;  // requests both solved
  int n_short = 0, n_val = 0;
  int current_scene = -1;
  for (const Selected& sel : selected) {
    const int i = sel.index;
    const CorpusTrajectory& t = w.corpus.trajectories[i];
    const std::vector<uint8_t>& free = w.corpus.free[t.scene];
    if (t.scene != current_scene) {
      if (!(s = checker->SetEnvironment(w.trees[t.scene], w.T_base_map)).ok()) return Fail(s.ToString());
      if (!(s = checker_unsliced->SetEnvironment(w.trees[t.scene], w.T_base_map)).ok()) return Fail(s.ToString());
      current_scene = t.scene;
    }
    const bool is_short = static_cast<int>(t.path.size()) <= kShortMaxSteps;
    n_short += is_short ? 1 : 0;
    n_val += t.split == "val" ? 1 : 0;
    DecodeRequest d;
    make_request(i, &d);

    // Decoders (model alone).
    DecodeResult g, b;
    Stopwatch sw;
    if (!(s = greedy.Decode(d, &g)).ok()) return Fail("trajectory " + t.id.dump() + ": greedy: " + s.ToString());
    const double g_cpu = sw.CpuMs();
    const bool g_ok = IsSuccessfulPath(d.start, g.path, d.waypoints, d.free, L);
    g_samples.Add(g, g_ok, is_short, g_cpu);
    DecodeResult gs;
    sw.Restart();
    if (!(s = greedy_spec.Decode(d, &gs)).ok()) return Fail("trajectory " + t.id.dump() + ": speculative greedy: " + s.ToString());
    const double gs_cpu = sw.CpuMs();
    gs_samples.Add(gs, IsSuccessfulPath(d.start, gs.path, d.waypoints, d.free, L), is_short, gs_cpu);
    spec_same_path += gs.path == g.path && gs.terminated == g.terminated;
    DecodeResult gss;
    sw.Restart();
    if (!(s = greedy_spec_straight.Decode(d, &gss)).ok()) return Fail("trajectory " + t.id.dump() + ": speculative greedy (straight): " + s.ToString());
    const double gss_cpu = sw.CpuMs();
    gss_samples.Add(gss, IsSuccessfulPath(d.start, gss.path, d.waypoints, d.free, L), is_short, gss_cpu);
    spec_straight_same_path += gss.path == g.path && gss.terminated == g.terminated;
    sw.Restart();
    if (!(s = beam.Decode(d, &b)).ok()) return Fail("trajectory " + t.id.dump() + ": beam: " + s.ToString());
    const double b_cpu = sw.CpuMs();
    const bool b_ok = IsSuccessfulPath(d.start, b.path, d.waypoints, d.free, L);
    b_samples.Add(b, b_ok, is_short, b_cpu);
    {
      DecodeResult br;
      sw.Restart();
      if (!(s = beam_rollout.Decode(d, &br)).ok()) return Fail("trajectory " + t.id.dump() + ": rollout beam: " + s.ToString());
      const double br_cpu = sw.CpuMs();
      br_samples.Add(br, IsSuccessfulPath(d.start, br.path, d.waypoints, d.free, L), is_short, br_cpu);
      br_rollout_calls += br.rollout_calls;
      br_leg_restarts += br.leg_restarts;
    }
    {
      struct Variant {
        LatticeDecoder* dec;
        DecodeSamples* samples;
        int* same;
        const char* name;
      };
      for (const Variant& v : {Variant{&beam_spec, &bs_samples, &bs_same, "speculative beam"},
                               Variant{&beam_pruned, &bp_samples, &bp_same, "pruned beam"},
                               Variant{&beam_pruned_spec, &bps_samples, &bps_same, "pruned speculative beam"},
                               Variant{&beam_pruned_spec_open, &bpso_samples, &bpso_same,
                                       "pruned speculative beam without the closed set"},
                               Variant{&beam_pruned_spec_fixed, &bpsf_samples, &bpsf_same,
                                       "pruned speculative beam, full draft every call"}}) {
        DecodeResult r;
        sw.Restart();
        if (!(s = v.dec->Decode(d, &r)).ok()) return Fail("trajectory " + t.id.dump() + ": " + v.name + ": " + s.ToString());
        const double cpu_ms = sw.CpuMs();
        v.samples->Add(r, IsSuccessfulPath(d.start, r.path, d.waypoints, d.free, L), is_short, cpu_ms);
        *v.same += r.path == b.path && r.terminated == b.terminated;
      }
    }

    // Warm: the runtime's policy with the scene prefix of this map already cached (a decode over
    // it first), then the speculative greedy decode and the full plan timed.
    {
      DecodeResult wr;
      if (!(s = warm_decoder.Decode(d, &wr)).ok()) return Fail("trajectory " + t.id.dump() + ": warm: " + s.ToString());
      sw.Restart();
      if (!(s = warm_decoder.Decode(d, &wr)).ok()) return Fail("trajectory " + t.id.dump() + ": warm: " + s.ToString());
      warm_decode_ms.push_back(sw.WallMs());
      if (wr.path.size() >= 50 && wr.path.size() <= 70) warm_decode_60_ms.push_back(wr.wall_ms);
      warm_reused += warm_policy->prefix_reused() ? 1 : 0;
    }

    // Peer 1: exact A* through the waypoints.
    std::vector<Cell> a_path;
    sw.Restart();
    const Status as = astar.PlanThrough(free, d.start, d.waypoints, &a_path);
    astar_ms.push_back(sw.WallMs());
    if (as.ok()) {
      ++astar_ok;
      if (g_ok && !a_path.empty()) astar_len_ratio_greedy.push_back(static_cast<double>(g.path.size()) / a_path.size());
      if (b_ok && !a_path.empty()) astar_len_ratio_beam.push_back(static_cast<double>(b.path.size()) / a_path.size());
    }

    const Vector6d& q_start = sel.q_start;
    IkSolver::Report rep;
    // IK per waypoint along the expert path, seeded by the previous solution.
    Vector6d q_prev = q_start;
    for (const Cell& c : t.path) {
      Vector6d q;
      sw.Restart();
      s = ik.SolveToolDown(centre(c), q_prev, &q, &rep);
      ik_ms.push_back(sw.WallMs());
      ++ik_n;
      if (s.ok() && rep.pos_err_m <= planner.config().tcp_tolerance_m) {
        ++ik_ok;
        q_prev = q;
      }
    }

    // The full plan.
    MotionPlan plan;
    MotionFailure failure;
    sw.Restart();
    const bool planned = planner.Plan(free, q_start, w.requests[i], &plan, &failure).ok();
    const double p_ms = sw.WallMs();
    plan_ms.push_back(p_ms);
    plan_all_decode_ms.push_back(plan.decode_ms);
    plan_cpu_ms.push_back(sw.CpuMs());
    plan_model_ok += plan.model_success ? 1 : 0;
    plan_fallback += plan.used_fallback ? 1 : 0;
    plan_retry_n += plan.used_retry ? 1 : 0;
    plan_retry_ok += plan.used_retry && plan.model_success ? 1 : 0;
    plan_cells_i = planned && plan.joint_fallback_segments == 0 ? plan.lattice_path.size() : 0;
    if (planned) {
      ++plan_ok;
      plan_ok_by_model += plan.model_success ? 1 : 0;
      plan_cycles += HasCycleWithinLeg(plan.lattice_path, plan.lattice_phases) ? 1 : 0;
      plan_ok_ms.push_back(p_ms);
      plan_decode_ms.push_back(plan.decode_ms);
      plan_astar_ms.push_back(plan.astar_ms);
      plan_ik_ms.push_back(plan.ik_ms);
      plan_collision_ms.push_back(plan.collision_ms);
      plan_timing_ms.push_back(plan.timing_ms);
      plan_max_dev.push_back(plan.max_deviation_rad);
      plan_configs.push_back(plan.configurations_checked);
      plan_repairs.push_back(plan.collision_repairs);
      plan_joint_segments += plan.joint_fallback_segments;
      plan_joint_plans += plan.joint_fallback_segments > 0 ? 1 : 0;
      if (plan.joint_fallback_segments > 0) plan_joint_ms.push_back(plan.joint_ms);
      plan_segments += static_cast<int>(plan.segments.size());
      // FCL over what is executed (every segment's timed samples, CheckSampledPath), timed on
      // its own; and the joint polyline through the waypoints (CheckPath), for comparison.
      PathReport prep;
      int configs = 0;
      bool executed_free = true;
      seg_results.clear();  // per segment: free, first colliding sample, configurations checked
      sw.Restart();
      for (const MotionSegment& seg : plan.segments) {
        if (seg.trajectory.size() == 0) continue;
        const bool free_seg = checker->CheckSampledPath(seg.trajectory.q, &prep).ok();
        executed_free = free_seg && executed_free;
        configs += prep.num_configurations_checked;
        seg_results.push_back({free_seg ? 1 : 0, prep.segment_index, prep.num_configurations_checked});
      }
      check_ms.push_back(sw.WallMs());
      check_configs.push_back(configs);
      {  // side by side: the same checks without the sliced broad phase; every result must agree
        PathReport ref;
        std::size_t k = 0;
        sw.Restart();
        for (const MotionSegment& seg : plan.segments) {
          if (seg.trajectory.size() == 0) continue;
          const bool free_seg = checker_unsliced->CheckSampledPath(seg.trajectory.q, &ref).ok();
          const std::array<int, 3> r{free_seg ? 1 : 0, ref.segment_index, ref.num_configurations_checked};
          check_unsliced_mismatch += r != seg_results[k++];
        }
        check_unsliced_ms.push_back(sw.WallMs());
      }
      if (!executed_free) {  // a planner bug: every segment was checked; say so, go on
        ++plans_failing_check;
        Progress("trajectory " + t.id.dump() + ": a returned plan's timed trajectory collides");
      }
      std::vector<Vector6d> q_path;
      for (const MotionSegment& seg : plan.segments) {
        for (std::size_t k = q_path.empty() ? 0 : 1; k < seg.q.size(); ++k) q_path.push_back(seg.q[k]);
      }
      polyline_collides += checker->CheckPath(q_path).ok() ? 0 : 1;
    } else {
      ++plan_failures[MotionFailureName(failure.kind)];
      Progress("trajectory " + t.id.dump() + ": no plan after " + std::to_string(plan.collision_repairs) +
               " repairs: " + failure.detail);
    }

    {  // The full plan, warm (its first decode finds the prefix of this map cached).
      MotionPlan wplan;
      sw.Restart();
      const bool ok = warm_planner.Plan(free, q_start, w.requests[i], &wplan).ok();
      warm_plan_ms.push_back(sw.WallMs());
      warm_plan_ok += ok ? 1 : 0;
    }

    {  // The full plan with the detour retry.
      MotionPlan dplan;
      sw.Restart();
      const bool ok = detour_planner.Plan(free, q_start, w.requests[i], &dplan).ok();
      dt_plan_ms.push_back(sw.WallMs());
      dt_plan_ok += ok ? 1 : 0;
      dt_joint += dplan.joint_fallback_segments > 0 ? 1 : 0;
      plan_detour += dplan.detour_retry ? 1 : 0;
      plan_detour_kept += dplan.detour_retry_kept ? 1 : 0;
      dt_cells_i = ok && dplan.joint_fallback_segments == 0 ? dplan.lattice_path.size() : 0;
    }

    {  // The full plan with beams that keep decoding at a dead end (no stop_at_dead_end).
      MotionPlan lplan;
      sw.Restart();
      const bool ok = loop_planner.Plan(free, q_start, w.requests[i], &lplan).ok();
      loop_plan_ms.push_back(sw.WallMs());
      loop_decode_ms.push_back(lplan.decode_ms);
      loop_plan_ok += ok ? 1 : 0;
      loop_cycles += ok && HasCycleWithinLeg(lplan.lattice_path, lplan.lattice_phases) ? 1 : 0;
      loop_fallback += lplan.used_fallback ? 1 : 0;
    }

    // The pipeline on A* paths.
    {
      MotionPlan aplan;
      sw.Restart();
      const bool ok = astar_planner.Plan(free, q_start, w.requests[i], &aplan).ok();
      aplan_ms.push_back(sw.WallMs());
      aplan_ok += ok ? 1 : 0;
      const double a_cells = ok ? static_cast<double>(aplan.lattice_path.size()) - 1.0 : 0.0;
      if (a_cells > 0 && aplan.joint_fallback_segments == 0 && plan_cells_i > 0 && dt_cells_i > 0) {
        // lattice_path holds the start cell
        cells_over_astar.push_back((static_cast<double>(plan_cells_i) - 1.0) / a_cells);
        dt_cells_over_astar.push_back((static_cast<double>(dt_cells_i) - 1.0) / a_cells);
      }
    }

    // Peer 2: OMPL between the IK solutions of the start and of each waypoint.
    goal_ik_ms.push_back(sel.goal_ik_ms);
    OmplPeer::Result orr;
    if (!(s = ompl->Solve(sel.q_chain, &orr)).ok()) return Fail("trajectory " + t.id.dump() + ": " + s.ToString());
    ompl_ms.push_back(orr.wall_ms);
    ompl_cpu_ms.push_back(orr.cpu_ms);
    ompl_segments += orr.segments_planned;
    if (orr.success) {
      ++ompl_ok;
      ompl_ok_ms.push_back(orr.wall_ms);
      if (planned) {
        paired_ours_ms.push_back(p_ms);
        paired_ompl_ms.push_back(orr.wall_ms);
      }
    } else {
      ++ompl_failures[orr.failure];
    }
  }

  // 5. KV cache: the policy alone, steps t = 0..100 of one episode (batch 1 = greedy, 5 = beam).
  Progress("KV-cache step timing");
  const int kv_steps = std::min(kKvSteps, policy->max_steps());
  std::vector<double> kv_60[2], kv_t10[2], kv_t100[2], kv_t0[2];
  {
    std::vector<StepFeatures> rows(args.beam);
    std::vector<float> logits(static_cast<std::size_t>(args.beam) * kNumLogits);
    for (int rep_i = 0; rep_i < args.kv_reps; ++rep_i) {
      const int i = selected[rep_i % n_bench].index;
      const CorpusTrajectory& t = w.corpus.trajectories[i];
      const LatticeRequest lr = ToLatticeRequest(w, i);
      for (int bi = 0; bi < 2; ++bi) {
        const int batch = bi == 0 ? 1 : args.beam;
        Stopwatch ep;
        const std::vector<uint8_t>& free = w.corpus.free[t.scene];
        if (!(s = policy->BeginEpisode(free.data(), free.size())).ok()) return Fail("KV loop: " + s.ToString());
        for (int step = 0; step < kv_steps; ++step) {
          for (int r = 0; r < batch; ++r) {
            StepFeatures& f = rows[r];
            f.cell = lr.start;
            f.goal = lr.waypoints.front();
            f.phase = lr.phases.front();
            f.task = lr.task;
            f.final = lr.waypoints.size() == 1;
            f.prev_move = step == 0 ? kTerminal : 0;
            f.t = step;
          }
          Stopwatch st;
          if (!(s = policy->Step(rows.data(), batch, logits.data())).ok()) return Fail("KV loop: " + s.ToString());
          const double ms = st.WallMs();
          if (step == 0) kv_t0[bi].push_back(ms);
          if (step == 10) kv_t10[bi].push_back(ms);
          if (step == 100) kv_t100[bi].push_back(ms);
          if (step == 59) kv_60[bi].push_back(ep.WallMs());
        }
      }
    }
  }

  // 6. Perception.
  Progress("depth integration");
  Json perception;
  for (const auto& [wd, ht] : {std::pair<int, int>{640, 480}, std::pair<int, int>{1280, 720}}) {
    IntegrationTiming it;
    s = BenchmarkIntegration(wd, ht, args.frames, OccupancyMap::Config(), L, &it);
    if (!s.ok()) return Fail("depth integration " + std::to_string(wd) + "x" + std::to_string(ht) + ": " + s.ToString());
    Json j;
    j["frames"] = it.frames;
    j["integrate_mean_ms"] = Round(it.integrate_mean_ms);
    j["integrate_max_ms"] = Round(it.integrate_max_ms);
    j["integrate_cpu_mean_ms"] = Round(it.integrate_cpu_mean_ms);
    j["lattice_update_mean_ms"] = Round(it.lattice_mean_ms);
    j["lattice_update_cpu_mean_ms"] = Round(it.lattice_cpu_mean_ms);
    j["total_mean_ms"] = Round(it.integrate_mean_ms + it.lattice_mean_ms);
    // Frame 0 builds the tree from nothing; the rest are the steady state of a running camera.
    j["first_frame_total_ms"] = Round(it.total_ms.front());
    if (it.total_ms.size() > 1) {
      const std::vector<double> steady(it.total_ms.begin() + 1, it.total_ms.end());
      const std::vector<double> steady_int(it.integrate_ms.begin() + 1, it.integrate_ms.end());
      j["steady"] = {{"frames", static_cast<int>(steady.size())},
                     {"total_ms", Summary(steady)},
                     {"integrate_ms", Summary(steady_int)}};
    }
    perception[std::to_string(wd) + "x" + std::to_string(ht)] = j;
  }

  // 7. Report.
  const PolicyModelInfo& info = policy->info();
  Json out;
  out["benchmark"] = "pathformer_bench";
  {
    std::string cmd;
    for (int i = 0; i < argc; ++i) cmd += (i ? " " : "") + std::string(argv[i]);
    out["command"] = cmd;
  }
  out["machine"] = {{"pinned_cpu", cpu},
                    {"ort_intra_op_threads", pc.intra_op_threads},
                    {"collision_broad_phase", args.broad_phase},
                    {"loadavg_start", LoadJson(load_start)},
                    {"loadavg_end", LoadJson(LoadAverage())},
                    {"note", "wall times on a shared core include time waiting for it; *_cpu_ms are thread CPU time"}};
  out["model"] = {{"source", model_source},
                  {"n_layers", info.n_layers},
                  {"d_model", info.d_model},
                  {"n_heads", info.n_heads},
                  {"n_prefix", info.n_prefix},
                  {"t_max", greedy.t_max()},
                  {"beam", beam.beam()}};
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

  Json dec;
  dec["beam_width"] = args.beam;  // of every decode.beam5* entry (--beam; the name keeps the default)
  dec["greedy"] = g_samples.ToJson();
  dec["greedy_speculative"] = gs_samples.ToJson();
  dec["greedy_speculative"]["draft"] = sc.speculative_draft;
  dec["greedy_speculative"]["paths_identical_to_greedy"] = spec_same_path;
  dec["greedy_speculative"]["speedup_p50_over_greedy"] =
      Ratio(P50(g_samples.traj_ms[0]), P50(gs_samples.traj_ms[0]));
  dec["greedy_speculative"]["draft_source"] = "manhattan";
  dec["greedy_speculative_straight"] = gss_samples.ToJson();
  dec["greedy_speculative_straight"]["draft"] = ssc.speculative_draft;
  dec["greedy_speculative_straight"]["draft_source"] = "straight";
  dec["greedy_speculative_straight"]["paths_identical_to_greedy"] = spec_straight_same_path;
  dec["greedy_speculative_warm"] = {
      {"source", "the runtime's policy with this map's scene prefix cached (decoded once before)"},
      {"prefix_reused", warm_reused},
      {"trajectory_ms", Summary(warm_decode_ms)},
      {"trajectory_ms_50_to_70_moves", Summary(warm_decode_60_ms)}};
  dec["beam5"] = b_samples.ToJson();
  dec["beam5"]["rollout"] = false;
  dec["beam5_rollout"] = br_samples.ToJson();
  dec["beam5_rollout"]["rollout"] = beam_rollout.rollout();
  dec["beam5_rollout"]["rollout_calls_per_request"] =
      br_samples.n > 0 ? static_cast<double>(br_rollout_calls) / br_samples.n : 0.0;
  dec["beam5_rollout"]["leg_best"] = beam_rollout.leg_best();
  dec["beam5_rollout"]["leg_restarts"] = br_leg_restarts;
  dec["beam5_speculative"] = bs_samples.ToJson();
  dec["beam5_speculative"]["draft"] = bsc.beam_speculative_draft;
  dec["beam5_speculative"]["paths_identical_to_beam5"] = bs_same;
  dec["beam5_pruned"] = bp_samples.ToJson();
  dec["beam5_pruned"]["prune_nats"] = bpc.beam_prune;
  dec["beam5_pruned"]["paths_identical_to_beam5"] = bp_same;
  dec["beam5_pruned_speculative"] = bps_samples.ToJson();
  dec["beam5_pruned_speculative"]["prune_nats"] = bpsc.beam_prune;
  dec["beam5_pruned_speculative"]["draft"] = bpsc.beam_speculative_draft;
  dec["beam5_pruned_speculative"]["paths_identical_to_beam5"] = bps_same;
  dec["beam5_pruned_speculative"]["adaptive_draft"] = bpsc.beam_adaptive_draft;
  dec["beam5_pruned_speculative_full_draft"] = bpsf_samples.ToJson();
  dec["beam5_pruned_speculative_full_draft"]["adaptive_draft"] = false;
  dec["beam5_pruned_speculative_full_draft"]["paths_identical_to_beam5"] = bpsf_same;
  dec["beam5_pruned_speculative_no_closed"] = bpso_samples.ToJson();
  dec["beam5_pruned_speculative_no_closed"]["closed"] = false;
  dec["beam5_pruned_speculative_no_closed"]["paths_identical_to_beam5"] = bpso_same;
  Json kv;
  kv["source"] = "OnnxPolicy::Step alone, one episode of t = 0..100, fixed features";
  kv["reps"] = args.kv_reps;
  kv["steps"] = kv_steps;
  kv["greedy_60_step_decode_ms_p50"] = Summary(kv_60[0]).value("p50", 0.0);
  kv["greedy_60_step_decode_ms"] = Summary(kv_60[0]);
  const char* kv_names[2] = {"batch1", "batch5"};  // batch5: decode.beam_width rows
  for (int bi = 0; bi < 2; ++bi) {
    Json k;
    k["step_ms_t0_prefix"] = Summary(kv_t0[bi]);
    k["step_ms_t10"] = Summary(kv_t10[bi]);
    k["step_ms_t100"] = Summary(kv_t100[bi]);
    k["t100_over_t10_p50"] = Ratio(P50(kv_t100[bi]), P50(kv_t10[bi]));
    kv[kv_names[bi]] = k;
  }
  kv["beam5_60_step_decode_ms"] = Summary(kv_60[1]);
  dec["kv_cache"] = kv;
  out["decode"] = dec;

  out["ik"] = {{"waypoints", ik_n},
               {"source", "expert path cells, tool down, seeded by the previous solution"},
               {"success_rate", Rate(ik_ok, ik_n)},
               {"ms_per_waypoint", Summary(ik_ms)}};
  out["collision"] = {{"plans", check_ms.size()},
                      {"source", "CheckSampledPath over each successful plan's timed samples (what is executed)"},
                      {"check_path_ms", Summary(check_ms)},
                      {"configurations_checked", Summary(check_configs)},
                      {"without_slices",
                       {{"source", "the same checks with CollisionChecker::Config::octree_slices off (the "
                                   "AABB broad phase alone), side by side"},
                        {"check_path_ms", Summary(check_unsliced_ms)},
                        {"segments_with_a_different_result", check_unsliced_mismatch}}},
                      {"returned_plans_in_collision", plans_failing_check},
                      {"returned_plans_whose_waypoint_polyline_touches", polyline_collides}};
  Json fp;
  fp["decoder"] = "greedy (the runtime's), beam-5 retry, A* fallback, joint-space (RRTConnect) last resort";
  fp["success_rate"] = Rate(plan_ok, n_bench);
  fp["ms"] = Summary(plan_ms);
  fp["cpu_ms"] = Summary(plan_cpu_ms);
  fp["ms_successful"] = Summary(plan_ok_ms);
  fp["model_success_rate"] = Rate(plan_model_ok, n_bench);
  fp["fallback_rate"] = Rate(plan_fallback, n_bench);
  fp["beam_retry"] = {{"source", "pruned speculative beam 5 after a failed greedy decode (RetryBeamConfig)"},
                      {"rate", Rate(plan_retry_n, n_bench)},
                      {"retries_the_beam_solved", plan_retry_ok}};
  fp["successful_by_model_alone"] = plan_ok_by_model;
  fp["breakdown_ms_successful"] = {{"decode", Summary(plan_decode_ms)},
                                   {"astar", Summary(plan_astar_ms)},
                                   {"ik", Summary(plan_ik_ms)},
                                   {"collision", Summary(plan_collision_ms)},
                                   {"timing", Summary(plan_timing_ms)}};
  fp["failures"] = plan_failures;
  fp["spline_max_deviation_rad"] = Summary(plan_max_dev);
  fp["segments"] = plan_segments;
  fp["configurations_checked_successful"] = Summary(plan_configs);
  fp["collision_repairs_successful"] = Summary(plan_repairs);
  fp["max_collision_repairs"] = planner.config().max_collision_repairs;
  fp["joint_fallback"] = {{"plans", plan_joint_plans},
                          {"segments", plan_joint_segments},
                          {"rate", Rate(plan_joint_plans, n_bench)},
                          {"joint_ms", Summary(plan_joint_ms)}};
  fp["collision_check"] = planner.config().check_timed_samples ? "timed samples (CheckSampledPath)" : "joint polyline (CheckPath)";
  fp["warm"] = {{"source", "the same requests, scene prefix of the map cached (the daemon re-planning on an unchanged map)"},
                {"success_rate", Rate(warm_plan_ok, n_bench)},
                {"ms", Summary(warm_plan_ms)}};
  fp["without_dead_end_stop"] = {
      {"source", "the same requests and planner, beams without stop_at_dead_end (the way back decoded to t_max)"},
      {"success_rate", Rate(loop_plan_ok, n_bench)},
      {"fallback_rate", Rate(loop_fallback, n_bench)},
      {"plans_with_a_cycle", loop_cycles},
      {"ms", Summary(loop_plan_ms)},
      {"decode_ms", Summary(loop_decode_ms)}};
  fp["lattice_cells_over_astar"] = Summary(cells_over_astar);
  fp["with_detour_retry"] = {
      {"source", "the same requests and planner with PlanLatticeOptions::detour_ratio = 1.2: a successful greedy "
                 "path longer than 1.2 x the L1 length through the waypoints + 2 cells is decoded again by the "
                 "retry beam, kept when shorter"},
      {"success_rate", Rate(dt_plan_ok, n_bench)},
      {"ms", Summary(dt_plan_ms)},
      {"retry_rate", Rate(plan_detour, n_bench)},
      {"kept", plan_detour_kept},
      {"joint_fallback_rate", Rate(dt_joint, n_bench)},
      {"lattice_cells_over_astar", Summary(dt_cells_over_astar)}};
  fp["decode_ms_all"] = Summary(plan_all_decode_ms);
  fp["plans_with_a_cycle"] = plan_cycles;  // lattice paths through a cell twice within a leg
  fp["astar_paths_instead_of_model"] = {{"success_rate", Rate(aplan_ok, n_bench)}, {"ms", Summary(aplan_ms)}};
  out["full_plan"] = fp;
  out["perception"] = perception;

  Json peers;
  peers["astar"] = {{"success_rate", Rate(astar_ok, n_bench)},
                    {"ms", Summary(astar_ms)},
                    {"greedy_decode_p50_over_astar_p50", Ratio(P50(g_samples.traj_ms[0]), P50(astar_ms))},
                    {"beam5_decode_p50_over_astar_p50", Ratio(P50(b_samples.traj_ms[0]), P50(astar_ms))},
                    {"full_plan_p50_over_astar_p50", Ratio(P50(plan_ms), P50(astar_ms))},
                    {"greedy_success_rate", Rate(g_samples.success, g_samples.n)},
                    {"beam5_success_rate", Rate(b_samples.success, b_samples.n)},
                    {"greedy_length_over_astar", Summary(astar_len_ratio_greedy)},
                    {"beam5_length_over_astar", Summary(astar_len_ratio_beam)}};
  const double ratio_target = 0.3;
  const Json ratio_all = Ratio(P50(plan_ms), P50(ompl_ms));
  Json om;
  om["planner"] = "RRTConnect (OMPL " PATHFORMER_OMPL_VERSION "), joint space, raw path";
  om["time_limit_s_per_segment"] = args.ompl_time_limit_s;
  om["seed"] = oc.seed;
  om["validity"] = "CollisionChecker::InCollision (same model and padding), URDF joint limits";
  om["segments"] = ompl_segments;
  om["success_rate"] = Rate(ompl_ok, n_bench);
  om["ms"] = Summary(ompl_ms);
  om["cpu_ms"] = Summary(ompl_cpu_ms);
  om["ms_successful"] = Summary(ompl_ok_ms);
  om["goal_ik_ms"] = Summary(goal_ik_ms);
  om["failures"] = ompl_failures;
  om["ours_full_plan_success_rate"] = Rate(plan_ok, n_bench);
  om["ours_full_plan_ms_p50"] = Summary(plan_ms).value("p50", 0.0);
  om["ours_over_ompl_p50"] = ratio_all;
  om["ours_over_ompl_p50_both_solved"] = Ratio(P50(paired_ours_ms), P50(paired_ompl_ms));
  om["both_solved"] = paired_ours_ms.size();
  om["ours_with_astar_paths_over_ompl_p50"] = Ratio(P50(aplan_ms), P50(ompl_ms));
  om["ratio_target"] = ratio_target;
  om["ours_warm_over_ompl_p50"] = Ratio(P50(warm_plan_ms), P50(ompl_ms));
  om["ours_warm_success_rate"] = Rate(warm_plan_ok, n_bench);
  // The target (cold, every scene prefix encoded): time ratio and a success rate not below OMPL's.
  om["meets_target"] = ratio_all.is_number()
                           ? Json(ratio_all.get<double>() <= ratio_target && plan_ok >= ompl_ok)
                           : Json(nullptr);
  peers["ompl_rrtconnect"] = om;
  out["peers"] = peers;
  out["auth"] = AuthBenchJson(1000, 30);  // sign / verify of a joint command (bench_auth.h)
  out["wall_s"] = Round(total.WallMs() / 1e3);

  std::cout << out.dump(2) << std::endl;
  return 0;
}
