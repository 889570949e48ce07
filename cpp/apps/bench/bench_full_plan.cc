#include "bench_full_plan.h"

#include <algorithm>
#include <cstdio>

namespace pathformer::bench {

bool HasCycleWithinLeg(const std::vector<Cell>& path, const std::vector<int>& phases) {
  std::vector<Cell> leg;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (i > 0 && i < phases.size() && phases[i] != phases[i - 1]) leg.clear();
    if (std::find(leg.begin(), leg.end(), path[i]) != leg.end()) return true;
    leg.push_back(path[i]);
  }
  return false;
}

void FullPlanMeasurement::MeasureIk(BenchRuntime& rt, const LatticeSpec& L, const CorpusTrajectory& t,
                                    const Vector6d& q_start) {
  IkSolver::Report rep;
  Vector6d q_prev = q_start;
  Stopwatch sw;
  for (const Cell& c : t.path) {
    Vector6d q;
    sw.Restart();
    const Status s = rt.ik->SolveToolDown(L.resolution_m * Eigen::Vector3d(c[0], c[1], c[2]), q_prev, &q, &rep);
    ik_ms_.push_back(sw.WallMs());
    ++ik_n_;
    if (s.ok() && rep.pos_err_m <= rt.planner->config().tcp_tolerance_m) {
      ++ik_ok_;
      q_prev = q;
    }
  }
}

void FullPlanMeasurement::Measure(BenchRuntime& rt, const Workload& w, const Selected& sel,
                                  PlanCollisionCheck* collision, bool* planned_out, double* plan_ms_out) {
  const int i = sel.index;
  const CorpusTrajectory& t = w.corpus.trajectories[i];
  const std::vector<uint8_t>& free = w.corpus.free[t.scene];
  const Vector6d& q_start = sel.q_start;
  Stopwatch sw;

  // The full plan.
  MotionPlan plan;
  MotionFailure failure;
  // The headline pays for the arm mask every plan (the daemon sets a new map before each); the
  // variants after it find this map's verdicts cached.
  if (rt.arm_mask) rt.arm_mask->Invalidate();
  sw.Restart();
  const bool planned = rt.planner->Plan(free, q_start, w.requests[i], &plan, &failure).ok();
  const double p_ms = sw.WallMs();
  plan_ms_.push_back(p_ms);
  plan_all_decode_ms_.push_back(plan.decode_ms);
  plan_cpu_ms_.push_back(sw.CpuMs());
  plan_model_ok_ += plan.model_success ? 1 : 0;
  plan_fallback_ += plan.used_fallback ? 1 : 0;
  plan_retry_n_ += plan.used_retry ? 1 : 0;
  plan_retry_ok_ += plan.used_retry && plan.model_success ? 1 : 0;
  const std::size_t plan_cells = planned && plan.joint_fallback_segments == 0 ? plan.lattice_path.size() : 0;
  first_path_collided_ += plan.first_path_collided ? 1 : 0;
  arm_relaxed_ += plan.arm_mask_relaxed ? 1 : 0;
  arm_mask_ms_.push_back(plan.arm_mask_ms);
  arm_mask_checks_.push_back(plan.arm_mask_checks);
  if (planned) {
    ++plan_ok_;
    plan_ok_by_model_ += plan.model_success ? 1 : 0;
    plan_cycles_ += HasCycleWithinLeg(plan.lattice_path, plan.lattice_phases) ? 1 : 0;
    plan_ok_ms_.push_back(p_ms);
    plan_decode_ms_.push_back(plan.decode_ms);
    plan_astar_ms_.push_back(plan.astar_ms);
    plan_ik_ms_.push_back(plan.ik_ms);
    plan_collision_ms_.push_back(plan.collision_ms);
    plan_timing_ms_.push_back(plan.timing_ms);
    plan_max_dev_.push_back(plan.max_deviation_rad);
    plan_configs_.push_back(plan.configurations_checked);
    plan_repairs_.push_back(plan.collision_repairs);
    plan_local_repairs_.push_back(plan.local_repairs);
    plan_reused_.push_back(plan.segments_reused);
    plan_joint_segments_ += plan.joint_fallback_segments;
    plan_joint_plans_ += plan.joint_fallback_segments > 0 ? 1 : 0;
    if (plan.joint_fallback_segments > 0) plan_joint_ms_.push_back(plan.joint_ms);
    plan_segments_ += static_cast<int>(plan.segments.size());
    plan_smooth_ms_.push_back(plan.smooth_ms);
    plan_smoothed_legs_.push_back(plan.smoothed_legs);
    plan_smooth_fallbacks_.push_back(plan.smoothing_fallbacks);
    collision->Measure(rt, plan, t.id.dump());
  }
  for (const std::string& line : plan.attempt_log) {
    // "<kind>: <detail>: <why>; joint-space pass": count the why.
    const std::size_t end = line.rfind("; joint-space pass");
    if (end == std::string::npos) continue;
    const std::size_t begin = line.rfind(": ", end);
    ++joint_reasons_[begin == std::string::npos ? line.substr(0, end) : line.substr(begin + 2, end - begin - 2)];
  }
  if (!planned) {
    ++plan_failures_[MotionFailureName(failure.kind)];
    std::fprintf(stderr, "pathformer_bench: trajectory %s: no plan after %d repairs: %s\n", t.id.dump().c_str(),
                 plan.collision_repairs, failure.detail.c_str());
  }

  {  // The runtime's planner on the TCP mask alone (no ArmLatticeMask), side by side.
    MotionPlan tplan;
    sw.Restart();
    const bool ok = rt.tcp_mask_planner->Plan(free, q_start, w.requests[i], &tplan).ok();
    tcp_ms_.push_back(sw.WallMs());
    tcp_ok_ += ok ? 1 : 0;
    tcp_first_collided_ += tplan.first_path_collided ? 1 : 0;
    tcp_joint_ += ok && tplan.joint_fallback_segments > 0 ? 1 : 0;
    if (ok) tcp_repairs_.push_back(tplan.collision_repairs);
  }

  {  // The runtime's planner with the wide beam as its first decoder (the default request).
    MotionPlan wplan;
    if (rt.arm_mask) rt.arm_mask->Invalidate();  // pays for the mask's verdicts as the headline does
    sw.Restart();
    const bool ok = rt.wide_planner->Plan(free, q_start, w.requests[i], &wplan).ok();
    wide_ms_.push_back(sw.WallMs());
    wide_cpu_ms_.push_back(sw.CpuMs());
    wide_ok_ += ok ? 1 : 0;
    wide_model_ok_ += wplan.model_success ? 1 : 0;
    wide_first_collided_ += wplan.first_path_collided ? 1 : 0;
    wide_joint_ += ok && wplan.joint_fallback_segments > 0 ? 1 : 0;
    wide_decode_ms_.push_back(wplan.decode_ms);
    if (ok) wide_repairs_.push_back(wplan.collision_repairs);
  }

  // Without the any-angle smoothing, and with its shortest-chain method (the arm mask's verdicts
  // made anew for each, as for the headline).
  MeasureVariant(rt, rt.unsmoothed_planner.get(), w, i, q_start, &unsmoothed_);
  MeasureVariant(rt, rt.shortest_planner.get(), w, i, q_start, &shortest_);

  {  // The same plan with the bounded collision check (BoundedPathChecker).
    MotionPlan bounded;
    sw.Restart();
    const bool ok = rt.bounded_planner->Plan(free, q_start, w.requests[i], &bounded).ok();
    bounded_ms_.push_back(sw.WallMs());
    bounded_ok_ += ok ? 1 : 0;
    if (ok) {
      bounded_collision_ms_.push_back(bounded.collision_ms);
      bounded_timing_ms_.push_back(bounded.timing_ms);
      bounded_configs_.push_back(bounded.configurations_checked);
      bounded_repairs_.push_back(bounded.collision_repairs);
    }
  }

  {  // The full plan, warm (its first decode finds the prefix of this map cached).
    MotionPlan wplan;
    sw.Restart();
    const bool ok = rt.warm_planner->Plan(free, q_start, w.requests[i], &wplan).ok();
    warm_plan_ms_.push_back(sw.WallMs());
    warm_plan_ok_ += ok ? 1 : 0;
  }

  std::size_t dt_cells = 0;
  {  // The full plan with the detour retry.
    MotionPlan dplan;
    sw.Restart();
    const bool ok = rt.detour_planner->Plan(free, q_start, w.requests[i], &dplan).ok();
    dt_plan_ms_.push_back(sw.WallMs());
    dt_plan_ok_ += ok ? 1 : 0;
    dt_joint_ += dplan.joint_fallback_segments > 0 ? 1 : 0;
    plan_detour_ += dplan.detour_retry ? 1 : 0;
    plan_detour_kept_ += dplan.detour_retry_kept ? 1 : 0;
    dt_cells = ok && dplan.joint_fallback_segments == 0 ? dplan.lattice_path.size() : 0;
  }

  {  // The full plan with beams that keep decoding at a dead end (no stop_at_dead_end).
    MotionPlan lplan;
    sw.Restart();
    const bool ok = rt.loop_planner->Plan(free, q_start, w.requests[i], &lplan).ok();
    loop_plan_ms_.push_back(sw.WallMs());
    loop_decode_ms_.push_back(lplan.decode_ms);
    loop_plan_ok_ += ok ? 1 : 0;
    loop_cycles_ += ok && HasCycleWithinLeg(lplan.lattice_path, lplan.lattice_phases) ? 1 : 0;
    loop_fallback_ += lplan.used_fallback ? 1 : 0;
  }

  // The pipeline on A* paths.
  {
    MotionPlan aplan;
    sw.Restart();
    const bool ok = rt.astar_planner->Plan(free, q_start, w.requests[i], &aplan).ok();
    aplan_ms_.push_back(sw.WallMs());
    aplan_ok_ += ok ? 1 : 0;
    const double a_cells = ok ? static_cast<double>(aplan.lattice_path.size()) - 1.0 : 0.0;
    if (a_cells > 0 && aplan.joint_fallback_segments == 0 && plan_cells > 0 && dt_cells > 0) {
      // lattice_path holds the start cell
      cells_over_astar_.push_back((static_cast<double>(plan_cells) - 1.0) / a_cells);
      dt_cells_over_astar_.push_back((static_cast<double>(dt_cells) - 1.0) / a_cells);
    }
  }
  *planned_out = planned;
  *plan_ms_out = p_ms;
  last_plan_ = std::move(plan);
}

void FullPlanMeasurement::MeasureVariant(BenchRuntime& rt, MotionPlanner* planner, const Workload& w, int i,
                                         const Vector6d& q_start, Variant* v) {
  const CorpusTrajectory& t = w.corpus.trajectories[i];
  const std::vector<uint8_t>& free = w.corpus.free[t.scene];
  if (rt.arm_mask) rt.arm_mask->Invalidate();
  Stopwatch sw;
  v->last = MotionPlan();
  v->last_ok = planner->Plan(free, q_start, w.requests[i], &v->last).ok();
  const double ms = sw.WallMs();
  v->ms.push_back(ms);
  if (!v->last_ok) return;
  const MotionPlan& p = v->last;
  ++v->ok;
  v->joint += p.joint_fallback_segments > 0 ? 1 : 0;
  v->ok_ms.push_back(ms);
  v->smooth_ms.push_back(p.smooth_ms);
  v->ik_ms.push_back(p.ik_ms);
  v->collision_ms.push_back(p.collision_ms);
  v->timing_ms.push_back(p.timing_ms);
  v->configs.push_back(p.configurations_checked);
  v->repairs.push_back(p.collision_repairs);
  v->fallbacks.push_back(p.smoothing_fallbacks);
  // What is executed, checked once more on its own (a planner bug if it collides).
  PathReport rep;
  bool in_collision = false;
  for (const MotionSegment& seg : p.segments) {
    if (seg.trajectory.size() > 0 && !rt.checker->CheckSampledPath(seg.trajectory.q, &rep).ok()) in_collision = true;
  }
  v->in_collision += in_collision ? 1 : 0;
}

Json FullPlanMeasurement::VariantJson(const Variant& v, int n_bench) {
  return {{"success_rate", Rate(v.ok, n_bench)},
          {"ms", Summary(v.ms)},
          {"ms_p99", Round(Percentile(v.ms, 99.0))},
          {"breakdown_ms_successful",
           {{"smoothing", Summary(v.smooth_ms)},
            {"ik", Summary(v.ik_ms)},
            {"collision", Summary(v.collision_ms)},
            {"timing", Summary(v.timing_ms)}}},
          {"configurations_checked_successful", Summary(v.configs)},
          {"collision_repairs_successful", Summary(v.repairs)},
          {"smoothing_fallbacks_successful", Summary(v.fallbacks)},
          {"joint_fallback_rate", Rate(v.joint, n_bench)},
          {"returned_plans_in_collision", v.in_collision}};
}

Json FullPlanMeasurement::IkJson() const {
  return {{"waypoints", ik_n_},
          {"source", "expert path cells, tool down, seeded by the previous solution"},
          {"success_rate", Rate(ik_ok_, ik_n_)},
          {"ms_per_waypoint", Summary(ik_ms_)}};
}

Json FullPlanMeasurement::BreakdownJson() const {
  return {{"decode", Summary(plan_decode_ms_)}, {"lattice_astar", Summary(plan_astar_ms_)},
          {"ik", Summary(plan_ik_ms_)},         {"collision", Summary(plan_collision_ms_)},
          {"timing", Summary(plan_timing_ms_)}, {"joint_space_when_used", Summary(plan_joint_ms_)},
          {"configurations_checked", Summary(plan_configs_)}};
}

Json FullPlanMeasurement::ToJson(const BenchRuntime& rt, int n_bench) const {
  const MotionPlanner::Config& pc = rt.planner->config();
  Json fp;
  fp["decoder"] = "greedy (the runtime's), beam-5 retry, A* fallback, joint-space (RRTConnect) last resort";
  fp["success_rate"] = Rate(plan_ok_, n_bench);
  fp["ms"] = Summary(plan_ms_);
  fp["cpu_ms"] = Summary(plan_cpu_ms_);
  fp["ms_successful"] = Summary(plan_ok_ms_);
  fp["model_success_rate"] = Rate(plan_model_ok_, n_bench);
  fp["fallback_rate"] = Rate(plan_fallback_, n_bench);
  fp["beam_retry"] = {{"source", "pruned speculative beam 5 after a failed greedy decode (RetryBeamConfig)"},
                      {"rate", Rate(plan_retry_n_, n_bench)},
                      {"retries_the_beam_solved", plan_retry_ok_}};
  fp["successful_by_model_alone"] = plan_ok_by_model_;
  fp["breakdown_ms_successful"] = {{"decode", Summary(plan_decode_ms_)},
                                   {"astar", Summary(plan_astar_ms_)},
                                   {"ik", Summary(plan_ik_ms_)},
                                   {"collision", Summary(plan_collision_ms_)},
                                   {"timing", Summary(plan_timing_ms_)}};
  fp["ms_p99_and_max"] = {{"p99", Round(Percentile(plan_ms_, 99.0))}, {"p95", Round(Percentile(plan_ms_, 95.0))}};
  fp["local_repairs_successful"] = Summary(plan_local_repairs_);
  fp["segments_reused_successful"] = Summary(plan_reused_);
  fp["joint_fallback_reasons"] = joint_reasons_;
  fp["failures"] = plan_failures_;
  fp["spline_max_deviation_rad"] = Summary(plan_max_dev_);
  fp["segments"] = plan_segments_;
  fp["configurations_checked_successful"] = Summary(plan_configs_);
  fp["collision_repairs_successful"] = Summary(plan_repairs_);
  fp["max_collision_repairs"] = pc.max_collision_repairs;
  fp["joint_fallback"] = {{"plans", plan_joint_plans_},
                          {"segments", plan_joint_segments_},
                          {"rate", Rate(plan_joint_plans_, n_bench)},
                          {"joint_ms", Summary(plan_joint_ms_)}};
  fp["collision_check"] = std::string(pc.check_timed_samples ? "timed samples" : "joint polyline") +
                          (pc.bounded_collision_check ? ", bounded (BoundedPathChecker)" : ", dense (every max_joint_step_rad)");
  fp["bounded_collision_check"] = {
      {"source", "the same requests and planner with MotionPlanner::Config::bounded_collision_check on "
                 "(BoundedPathChecker: the polyline through the samples certified by the swept-motion bound), "
                 "side by side"},
      {"success_rate", Rate(bounded_ok_, n_bench)},
      {"ms", Summary(bounded_ms_)},
      {"collision_ms_successful", Summary(bounded_collision_ms_)},
      {"timing_ms_successful", Summary(bounded_timing_ms_)},
      {"configurations_checked_successful", Summary(bounded_configs_)},
      {"collision_repairs_successful", Summary(bounded_repairs_)},
      {"collision_ms_p50_bounded_over_dense",
       Ratio(Percentile(bounded_collision_ms_, 50.0), Percentile(plan_collision_ms_, 50.0))},
      {"configurations_p50_bounded_over_dense",
       Ratio(Percentile(bounded_configs_, 50.0), Percentile(plan_configs_, 50.0))}};
  fp["warm"] = {{"source", "the same requests, scene prefix of the map cached (the daemon re-planning on an unchanged map)"},
                {"success_rate", Rate(warm_plan_ok_, n_bench)},
                {"ms", Summary(warm_plan_ms_)}};
  fp["without_dead_end_stop"] = {
      {"source", "the same requests and planner, beams without stop_at_dead_end (the way back decoded to t_max)"},
      {"success_rate", Rate(loop_plan_ok_, n_bench)},
      {"fallback_rate", Rate(loop_fallback_, n_bench)},
      {"plans_with_a_cycle", loop_cycles_},
      {"ms", Summary(loop_plan_ms_)},
      {"decode_ms", Summary(loop_decode_ms_)}};
  fp["lattice_cells_over_astar"] = Summary(cells_over_astar_);
  fp["with_detour_retry"] = {
      {"source", "the same requests and planner with PlanLatticeOptions::detour_ratio = 1.2: a successful greedy "
                 "path longer than 1.2 x the L1 length through the waypoints + 2 cells is decoded again by the "
                 "retry beam, kept when shorter"},
      {"success_rate", Rate(dt_plan_ok_, n_bench)},
      {"ms", Summary(dt_plan_ms_)},
      {"retry_rate", Rate(plan_detour_, n_bench)},
      {"kept", plan_detour_kept_},
      {"joint_fallback_rate", Rate(dt_joint_, n_bench)},
      {"lattice_cells_over_astar", Summary(dt_cells_over_astar_)}};
  fp["arm_mask"] = {
      {"source", rt.arm_mask ? "ArmLatticeMask: cells where the arm (every link, at the cell's tool-down IK "
                               "posture) collides are refused to the decoder and A*, decided lazily as they meet "
                               "them; the verdicts are made anew for every plan (their cost is inside ms)"
                             : "off (--no-arm-mask)"},
      {"prepare_ms", Round(rt.arm_mask_prepare_ms)},
      {"ms", Summary(arm_mask_ms_)},
      {"cells_checked_lazily", Summary(arm_mask_checks_)},
      {"plans_relaxed_to_the_tcp_mask", arm_relaxed_},
      {"first_path_collision_rate", Rate(first_path_collided_, n_bench)}};
  fp["without_arm_mask"] = {
      {"source", "the runtime's planner on the TCP mask alone (no ArmLatticeMask), the same requests, side by side"},
      {"success_rate", Rate(tcp_ok_, n_bench)},
      {"ms", Summary(tcp_ms_)},
      {"collision_repairs_successful", Summary(tcp_repairs_)},
      {"joint_fallback_rate", Rate(tcp_joint_, n_bench)},
      {"first_path_collision_rate", Rate(tcp_first_collided_, n_bench)}};
  fp["wide_beam_first"] = {
      {"source", "the runtime's planner with the wide beam (WideBeamConfig) as its first decoder, as "
                 "pathformer_cmd requests by default; retry beam, A*, joint-space pass as above; the same "
                 "requests, side by side, the arm mask's verdicts made anew for every plan"},
      {"success_rate", Rate(wide_ok_, n_bench)},
      {"ms", Summary(wide_ms_)},
      {"cpu_ms", Summary(wide_cpu_ms_)},
      {"decode_ms", Summary(wide_decode_ms_)},
      {"model_success_rate", Rate(wide_model_ok_, n_bench)},
      {"first_path_collision_rate", Rate(wide_first_collided_, n_bench)},
      {"collision_repairs_successful", Summary(wide_repairs_)},
      {"joint_fallback_rate", Rate(wide_joint_, n_bench)}};
  fp["smoothing"] = {
      {"source", std::string("MotionPlanner::Config::smooth_path (PathSmoother, ") +
                     (pc.smooth_path ? "on" : "off") + " in the headline): each leg string-pulled into straight "
                     "segments whose supercover cells are free and allowed by the arm mask, followed in Cartesian "
                     "space; a smoothed leg that fails goes back to its cells. The same requests, side by side; "
                     "path quality against OMPL in peers.path_quality*"},
      {"headline",
       {{"method", pc.smoother.method == PathSmoother::Config::Method::kGreedy ? "greedy" : "shortest"},
        {"smoothing_ms_successful", Summary(plan_smooth_ms_)},
        {"smoothed_legs_successful", Summary(plan_smoothed_legs_)},
        {"smoothing_fallbacks_successful", Summary(plan_smooth_fallbacks_)}}},
      {"without_smoothing", VariantJson(unsmoothed_, n_bench)},
      {"shortest_chain", VariantJson(shortest_, n_bench)}};
  fp["decode_ms_all"] = Summary(plan_all_decode_ms_);
  fp["plans_with_a_cycle"] = plan_cycles_;  // lattice paths through a cell twice within a leg
  fp["astar_paths_instead_of_model"] = {{"success_rate", Rate(aplan_ok_, n_bench)}, {"ms", Summary(aplan_ms_)}};
  return fp;
}

}  // namespace pathformer::bench
