#include "bench_runtime.h"

#include "bench_stats.h"

#include <algorithm>

#include "pathformer/planning/planner.h"
#include "pathformer/policy/embedded_model.h"

namespace pathformer::bench {

Status BuildRuntime(const Args& args, const Workload& w, BenchRuntime* rt) {
  const LatticeSpec& L = w.corpus.lattice;
  Status s;
  if (!(s = RobotModel::Load(PATHFORMER_DEFAULT_URDF, &rt->model)).ok()) return Status(s.code(), s.ToString());
  rt->ik = std::make_unique<IkSolver>(rt->model);
  CollisionChecker::Config cc;
  cc.octree_broad_phase = args.broad_phase;
  if (!(s = CollisionChecker::Create(cc, &rt->checker)).ok()) return Status(s.code(), s.ToString());
  CollisionChecker::Config ccu = cc;
  ccu.octree_slices = false;
  if (!(s = CollisionChecker::Create(ccu, &rt->checker_unsliced)).ok()) return Status(s.code(), s.ToString());
  if (!(s = TrajectoryTimer::Create(TrajectoryTimer::Config(), &rt->timer)).ok()) return Status(s.code(), s.ToString());

  OnnxPolicy::Config& pc = rt->pc;
  pc.intra_op_threads = 1;
  // Two rows per hypothesis: the rollout beam's drafted rollouts run both passes in one call.
  pc.max_batch = std::max(2 * std::max(args.beam, kRetryBeamWidth), kWideBeamWidth);
  for (const WideVariant& v : kWideFrontier) pc.max_batch = std::max(pc.max_batch, v.width);
  pc.expected_lattice = L;
  rt->draft = args.draft > 0 ? args.draft : LatticeDecoder::Config().speculative_draft;
  pc.max_tokens_per_step = std::max(pc.max_tokens_per_step, rt->draft + 1);
  pc.cache_scene_prefix = false;
  OnnxPolicy::Config warm_pc = pc;
  warm_pc.cache_scene_prefix = true;
  rt->model_source = args.model;
  if (!args.model.empty()) {
    s = OnnxPolicy::LoadFromFile(args.model, pc, &rt->policy);
    if (s.ok()) s = OnnxPolicy::LoadFromFile(args.model, warm_pc, &rt->warm_policy);
  } else {
    const EmbeddedBytes b = EmbeddedModelBytes();
    rt->model_source = std::string("embedded:") + EmbeddedModelSource();
    s = OnnxPolicy::LoadFromBytes(b.data, b.size, pc, &rt->policy);
    if (s.ok()) s = OnnxPolicy::LoadFromBytes(b.data, b.size, warm_pc, &rt->warm_policy);
  }
  if (!s.ok()) return Status(s.code(), "model " + rt->model_source + ": " + s.ToString());
  OnnxPolicy* policy = rt->policy.get();
  auto make = [&](const LatticeDecoder::Config& c, OnnxPolicy* p = nullptr) {
    return std::make_unique<LatticeDecoder>(p != nullptr ? p : policy, c);
  };

  LatticeDecoder::Config gc;
  gc.mode = LatticeDecoder::Mode::kGreedy;
  gc.record_step_times = true;
  gc.speculative_draft = 0;  // one token per policy call
  rt->greedy = make(gc);
  rt->sc = gc;
  rt->sc.speculative_draft = rt->draft;  // the runtime's default unless --draft
  rt->greedy_spec = make(rt->sc);
  rt->ssc = rt->sc;  // the straight-run draft, side by side
  rt->ssc.draft_source = LatticeDecoder::Config::DraftSource::kStraight;
  rt->greedy_spec_straight = make(rt->ssc);
  LatticeDecoder::Config bc;
  bc.mode = LatticeDecoder::Mode::kBeam;
  bc.beam = args.beam;
  bc.record_step_times = true;
  // The one-token beam with the value head (its speculative and pruned variants below are the
  // runtime's retry family, which keeps the head); the exported default's rollout beam (the
  // model-alone D1 decoder) is timed beside it.
  const LatticeDecoder::Config brc = bc;
  bc.rollout = false;
  rt->beam = make(bc);
  rt->beam_rollout = make(brc);
  LatticeDecoder::Config brrc = brc;  // its rollouts one move per call: the reference it must equal
  brrc.rollout_speculative_draft = 0;
  rt->beam_rollout_ref = make(brrc);
  LatticeDecoder::Config brsc = brc;  // every pass of a step as rows of shared calls
  brsc.rollout_draft_rows = pc.max_batch;
  rt->beam_rollout_shared = make(brsc);
  // Beam variants against the exact one-token beam: speculative (exact), pruned, both.
  rt->bsc = bc;
  rt->bsc.beam_speculative_draft = rt->draft;
  rt->beam_spec = make(rt->bsc);
  rt->bpc = bc;
  rt->bpc.beam_prune = args.beam_prune;
  rt->beam_pruned = make(rt->bpc);
  rt->bpsc = rt->bpc;
  rt->bpsc.beam_speculative_draft = rt->bsc.beam_speculative_draft;
  rt->beam_pruned_spec = make(rt->bpsc);
  LatticeDecoder::Config bpsoc = rt->bpsc;  // the same without the closed set: its cost side by side
  bpsoc.closed = false;
  rt->beam_pruned_spec_open = make(bpsoc);
  LatticeDecoder::Config bpsfc = rt->bpsc;  // the full draft every call, side by side
  bpsfc.beam_adaptive_draft = false;
  rt->beam_pruned_spec_fixed = make(bpsfc);
  rt->wbc = WideBeamConfig();
  rt->wbc.beam_speculative_draft = rt->draft;
  rt->wbc.stop_at_dead_end = false;  // model-alone, like the other variants
  rt->wbc.record_step_times = true;
  rt->beam_wide = make(rt->wbc);
  LatticeDecoder::Config wrc = rt->wbc;
  wrc.beam_speculative_draft = 0;
  rt->beam_wide_ref = make(wrc);
  LatticeDecoder::Config wcc = rt->wbc;
  wcc.beam_draft_tokens = kWideCapTokens;
  rt->beam_wide_uncapped = make(wcc);
  for (const WideVariant& v : kWideFrontier) {
    LatticeDecoder::Config fc = rt->wbc;
    fc.beam = v.width;
    fc.beam_draft_tokens = v.tokens;
    rt->beam_wide_frontier.push_back(make(fc));
  }
  // The runtime's: speculative greedy, no step timing.
  LatticeDecoder::Config plan_dc = RuntimeDecoderConfig(LatticeDecoder::Mode::kGreedy);
  plan_dc.speculative_draft = rt->draft;
  rt->plan_decoder = make(plan_dc);
  rt->warm_decoder = make(plan_dc, rt->warm_policy.get());
  // The runtime's retry after a failed greedy decode (pathformer_rt planning.retry_beam_width).
  rt->plan_retry = make(RetryBeamConfig(kRetryBeamWidth));
  rt->warm_retry = make(RetryBeamConfig(kRetryBeamWidth), rt->warm_policy.get());
  // Beams that do not stop at a dead end (they decode their way back to t_max): what
  // LatticeDecoder::Config::stop_at_dead_end buys, side by side.
  LatticeDecoder::Config retry_loop_cfg = RetryBeamConfig(kRetryBeamWidth);
  retry_loop_cfg.stop_at_dead_end = false;
  rt->plan_retry_loop = make(retry_loop_cfg);
  rt->astar = std::make_unique<AStarPlanner>(L);
  rt->plan_astar = std::make_unique<AStarPlanner>(L);

  IkSolver* ik = rt->ik.get();
  CollisionChecker* checker = rt->checker.get();
  const TrajectoryTimer* timer = rt->timer.get();
  auto planner = [&](LatticeDecoder* dec, const MotionPlanner::Config& c) {
    return std::make_unique<MotionPlanner>(L, dec, rt->plan_astar.get(), ik, checker, timer, c);
  };
  rt->planner = planner(rt->plan_decoder.get(), MotionPlanner::Config());
  // The same pipeline without the model (A* lattice paths): what IK + collision + timing cost.
  rt->astar_planner = planner(nullptr, MotionPlanner::Config());
  rt->warm_planner = planner(rt->warm_decoder.get(), MotionPlanner::Config());
  rt->planner->SetRetryDecoder(rt->plan_retry.get());
  rt->warm_planner->SetRetryDecoder(rt->warm_retry.get());
  MotionPlanner::Config bounded_cfg;
  bounded_cfg.bounded_collision_check = true;
  rt->bounded_planner = planner(rt->plan_decoder.get(), bounded_cfg);
  rt->bounded_planner->SetRetryDecoder(rt->plan_retry.get());
  if (!(s = BoundedPathChecker::Create(checker, MotionPlanner::Config().bounded_check, &rt->bounded)).ok()) {
    return Status(s.code(), s.ToString());
  }
  rt->loop_planner = planner(rt->plan_decoder.get(), MotionPlanner::Config());
  rt->loop_planner->SetRetryDecoder(rt->plan_retry_loop.get());
  // The detour retry (PlanLatticeOptions::detour_ratio 1.2: a successful greedy detour decoded
  // again by the retry beam, the shorter path kept).
  MotionPlanner::Config detour_cfg;
  detour_cfg.lattice.detour_ratio = 1.2;
  rt->detour_planner = planner(rt->plan_decoder.get(), detour_cfg);
  rt->detour_planner->SetRetryDecoder(rt->plan_retry.get());
  rt->oc.time_limit_s = args.ompl_time_limit_s;
  rt->oc.max_joint_step_rad = checker->config().max_joint_step_rad;
  rt->oc.simplify_time_s = args.ompl_simplify_s;
  if (!(s = OmplPeer::Create(rt->model, checker, rt->oc, &rt->ompl)).ok()) return Status(s.code(), s.ToString());
  // The runtime's last resort (as the daemon sets it up), after the peer seeded OMPL's RNG.
  if (!(s = JointSpacePlanner::Create(rt->model, checker, L, JointSpacePlanner::Config(), &rt->joint)).ok()) return Status(s.code(), s.ToString());
  // Its TCP region: the union of the scenes' free masks (a subset of Omega; the corpus holds no
  // Omega of its own).
  rt->tcp_region.assign(L.num_cells(), 0);
  for (const std::vector<uint8_t>& f : w.corpus.free) {
    for (std::size_t c = 0; c < f.size() && c < rt->tcp_region.size(); ++c) rt->tcp_region[c] |= f[c];
  }
  rt->tcp_mask_planner = planner(rt->plan_decoder.get(), MotionPlanner::Config());
  rt->tcp_mask_planner->SetRetryDecoder(rt->plan_retry.get());
  LatticeDecoder::Config plan_wc = WideBeamConfig();  // as the daemon's wide decoder
  plan_wc.beam_speculative_draft = rt->draft;
  rt->plan_wide_decoder = make(plan_wc);
  rt->wide_planner = planner(rt->plan_wide_decoder.get(), MotionPlanner::Config());
  rt->wide_planner->SetRetryDecoder(rt->plan_retry.get());
  MotionPlanner::Config unsmoothed_cfg;
  unsmoothed_cfg.smooth_path = false;
  rt->unsmoothed_planner = planner(rt->plan_decoder.get(), unsmoothed_cfg);
  rt->unsmoothed_planner->SetRetryDecoder(rt->plan_retry.get());
  MotionPlanner::Config shortest_cfg;
  shortest_cfg.smooth_path = true;
  shortest_cfg.smoother.method = PathSmoother::Config::Method::kShortest;
  rt->shortest_planner = planner(rt->plan_decoder.get(), shortest_cfg);
  rt->shortest_planner->SetRetryDecoder(rt->plan_retry.get());
  for (MotionPlanner* p : {rt->unsmoothed_planner.get(), rt->shortest_planner.get(), rt->planner.get(), rt->warm_planner.get(), rt->loop_planner.get(), rt->detour_planner.get(),
                           rt->astar_planner.get(), rt->bounded_planner.get(), rt->tcp_mask_planner.get(),
                           rt->wide_planner.get()}) {
    p->SetJointFallback(rt->joint.get(), &rt->tcp_region);
  }
  // Start states are solved from home, as a robot coming from home would be.
  if (!(s = ik->SolveToolDown({0.2, 0.0, 0.2}, Vector6d::Zero(), &rt->q_home)).ok()) {
    return Status(s.code(), "home IK: " + s.ToString());
  }
  if (args.arm_mask) {
    ArmLatticeMask::Config mc;
    mc.q_root = rt->q_home;
    mc.tcp_tolerance_m = rt->planner->config().tcp_tolerance_m;
    if (!(s = ArmLatticeMask::Create(L, ik, checker, mc, &rt->arm_mask)).ok()) return Status(s.code(), s.ToString());
    Stopwatch sw;
    if (!(s = rt->arm_mask->Prepare(rt->tcp_region)).ok()) return Status(s.code(), s.ToString());
    rt->arm_mask_prepare_ms = sw.WallMs();
    for (MotionPlanner* p : {rt->planner.get(), rt->warm_planner.get(), rt->loop_planner.get(),
                             rt->detour_planner.get(), rt->astar_planner.get(), rt->bounded_planner.get(),
                             rt->wide_planner.get(), rt->unsmoothed_planner.get(), rt->shortest_planner.get()}) {
      p->SetArmMask(rt->arm_mask.get());
    }
  }
  return Status::Ok();
}

}  // namespace pathformer::bench
