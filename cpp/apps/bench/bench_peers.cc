#include "bench_peers.h"

#ifndef PATHFORMER_OMPL_VERSION
#define PATHFORMER_OMPL_VERSION "?"
#endif

namespace pathformer::bench {
namespace {

double P50(const std::vector<double>& v) { return Percentile(v, 50.0); }

}  // namespace

void PeerComparison::MeasureAStar(BenchRuntime& rt, const DecodeRequest& d, const DecodeResult& g, bool g_ok,
                                  const DecodeResult& b, bool b_ok) {
  std::vector<Cell> a_path;
  Stopwatch sw;
  const Status as = rt.astar->PlanThrough(*d.free, d.start, d.waypoints, &a_path);
  astar_ms_.push_back(sw.WallMs());
  if (as.ok()) {
    ++astar_ok_;
    if (g_ok && !a_path.empty()) astar_len_ratio_greedy_.push_back(static_cast<double>(g.path.size()) / a_path.size());
    if (b_ok && !a_path.empty()) astar_len_ratio_beam_.push_back(static_cast<double>(b.path.size()) / a_path.size());
  }
}

Status PeerComparison::MeasureOmpl(BenchRuntime& rt, const Selected& sel, const std::string& id,
                                   const OursOutcome& ours, std::FILE* plan_log) {
  goal_ik_ms_.push_back(sel.goal_ik_ms);
  OmplPeer::Result orr;
  const Status s = rt.ompl->Solve(sel.q_chain, &orr);
  if (!s.ok()) return Status(s.code(), "trajectory " + id + ": " + s.ToString());
  ompl_ms_.push_back(orr.wall_ms);
  ompl_cpu_ms_.push_back(orr.cpu_ms);
  ompl_segments_ += orr.segments_planned;
  PathQuality ompl_q;
  bool ompl_timed = false;
  if (orr.success) {
    ++ompl_ok_;
    ompl_ok_ms_.push_back(orr.wall_ms);
    ompl_simplified_ms_.push_back(orr.wall_ms + orr.simplify_ms);
    ompl_solve_ms_.push_back(orr.solve_ms);
    ompl_collision_ms_.push_back(orr.collision_ms);
    ompl_simplify_ms_.push_back(orr.simplify_ms);
    ompl_states_.push_back(orr.states_checked);
    // The simplified path, timed as ours is (what a MoveIt user would execute).
    Stopwatch sw;
    ompl_timed = true;
    const double hz = rt.timer->config().servo_rate_hz;
    for (const std::vector<Vector6d>& path : orr.simplified_paths) {
      TimedTrajectory tr;
      sw.Restart();
      const bool ok = rt.timer->Time(path, &tr).ok();
      const double t_ms = sw.WallMs();
      if (!ok) {
        ompl_timed = false;
        break;
      }
      AddSegmentQuality(rt.model, path, tr, hz, &ompl_q);
      if (&path == &orr.simplified_paths.front()) ompl_timing_ms_.push_back(0.0);
      ompl_timing_ms_.back() += t_ms;
    }
    ompl_timing_failures_ += ompl_timed ? 0 : 1;
    if (ours.planned) {
      paired_ours_ms_.push_back(ours.plan_ms);
      paired_ompl_ms_.push_back(orr.wall_ms);
    }
  } else {
    ++ompl_failures_[orr.failure];
  }
  auto quality = [&](const MotionPlan& p) {
    PathQuality q;
    for (const MotionSegment& seg : p.segments) {
      if (seg.trajectory.size() == 0) continue;
      AddSegmentQuality(rt.model, seg.q, seg.trajectory, rt.timer->config().servo_rate_hz, &q);
    }
    return q;
  };
  PathQuality ours_q;
  if (ours.planned && ours.plan != nullptr) {
    ours_q = quality(*ours.plan);
    // The variants on the requests all three solved (the headline's pairs), side by side.
    if (ompl_timed && ours.unsmoothed != nullptr && ours.shortest != nullptr) {
      quality_.Add(ours_q, ompl_q);
      quality_unsmoothed_.Add(quality(*ours.unsmoothed), ompl_q);
      quality_shortest_.Add(quality(*ours.shortest), ompl_q);
    }
  }
  growth_.push_back({ours.expert_steps, ours.clutter_cells, ours.planned, orr.success, ours.plan_ms, orr.wall_ms});
  if (plan_log != nullptr && ours.plan != nullptr) {
    const MotionPlan& p = *ours.plan;
    Json line = {{"id", Json::parse(id, nullptr, false)},
                 {"expert_steps", ours.expert_steps},
                 {"clutter_cells", ours.clutter_cells},
                 {"planned", ours.planned},
                 {"ms", Round(ours.plan_ms)},
                 {"decode_ms", Round(p.decode_ms)},
                 {"astar_ms", Round(p.astar_ms)},
                 {"ik_ms", Round(p.ik_ms)},
                 {"collision_ms", Round(p.collision_ms)},
                 {"timing_ms", Round(p.timing_ms)},
                 {"joint_ms", Round(p.joint_ms)},
                 {"configurations_checked", p.configurations_checked},
                 {"model_success", p.model_success},
                 {"used_retry", p.used_retry},
                 {"collision_repairs", p.collision_repairs},
                 {"local_repairs", p.local_repairs},
                 {"first_path_collided", p.first_path_collided},
                 {"arm_mask_ms", p.arm_mask_ms},
                 {"arm_mask_checks", p.arm_mask_checks},
                 {"arm_mask_relaxed", p.arm_mask_relaxed},
                 {"segments_reused", p.segments_reused},
                 {"joint_fallback_segments", p.joint_fallback_segments},
                 {"smooth_ms", Round(p.smooth_ms)},
                 {"smoothed_legs", p.smoothed_legs},
                 {"smoothing_fallbacks", p.smoothing_fallbacks},
                 {"attempts", p.attempt_log},
                 {"ompl_ms", Round(orr.wall_ms)},
                 {"ompl_simplify_ms", Round(orr.simplify_ms)},
                 {"ompl_success", orr.success}};
    if (ours.planned) {
      line["tcp_length_m"] = Round(ours_q.tcp_length_m);
      line["joint_length_rad"] = Round(ours_q.joint_length_rad);
    }
    if (ompl_timed) {
      line["ompl_tcp_length_m"] = Round(ompl_q.tcp_length_m);
      line["ompl_joint_length_rad"] = Round(ompl_q.joint_length_rad);
    }
    std::fprintf(plan_log, "%s\n", line.dump().c_str());
  }
  return Status::Ok();
}

Json PeerComparison::GrowthJson() const {
  // Path length: the expert's steps; clutter: terciles of the scenes' occupied cells.
  std::vector<double> clutter;
  for (const Growth& g : growth_) clutter.push_back(g.clutter);
  const double c1 = Percentile(clutter, 100.0 / 3.0), c2 = Percentile(clutter, 200.0 / 3.0);
  auto bin = [&](auto pred) {
    std::vector<double> ours, ompl, steps;
    for (const Growth& g : growth_) {
      if (!pred(g)) continue;
      steps.push_back(g.steps);
      if (g.ours_ok) ours.push_back(g.ours_ms);
      if (g.ompl_ok) ompl.push_back(g.ompl_ms);
    }
    return Json{{"requests", steps.size()},
                {"expert_steps_p50", Round(Percentile(steps, 50.0))},
                {"ours_full_plan_ms", Summary(ours)},
                {"ompl_rrtconnect_ms", Summary(ompl)}};
  };
  Json length = {{"short (<= 30 steps)", bin([](const Growth& g) { return g.steps <= 30; })},
                 {"~60 (50-70 steps)", bin([](const Growth& g) { return g.steps >= 50 && g.steps <= 70; })},
                 {"long (> 70 steps)", bin([](const Growth& g) { return g.steps > 70; })},
                 {"31-49 steps", bin([](const Growth& g) { return g.steps > 30 && g.steps < 50; })}};
  Json cl = {{"thresholds_occupied_cells", Json::array({Round(c1), Round(c2)})},
             {"low", bin([&](const Growth& g) { return g.clutter <= c1; })},
             {"medium", bin([&](const Growth& g) { return g.clutter > c1 && g.clutter <= c2; })},
             {"high", bin([&](const Growth& g) { return g.clutter > c2; })}};
  return {{"by_path_length", length}, {"by_clutter", cl}};
}

Json PeerComparison::ToJson(const BenchRuntime& rt, const Args& args, const DecoderComparison& dec,
                            const FullPlanMeasurement& fp, int n_bench) const {
  const std::vector<double>& plan_ms = fp.plan_ms();
  const DecodeSamples& g = dec.greedy();
  const DecodeSamples& b = dec.beam();
  Json peers;
  peers["astar"] = {{"success_rate", Rate(astar_ok_, n_bench)},
                    {"ms", Summary(astar_ms_)},
                    {"greedy_decode_p50_over_astar_p50", Ratio(P50(g.traj_ms[0]), P50(astar_ms_))},
                    {"beam5_decode_p50_over_astar_p50", Ratio(P50(b.traj_ms[0]), P50(astar_ms_))},
                    {"full_plan_p50_over_astar_p50", Ratio(P50(plan_ms), P50(astar_ms_))},
                    {"greedy_success_rate", Rate(g.success, g.n)},
                    {"beam5_success_rate", Rate(b.success, b.n)},
                    {"greedy_length_over_astar", Summary(astar_len_ratio_greedy_)},
                    {"beam5_length_over_astar", Summary(astar_len_ratio_beam_)}};
  const double ratio_target = 0.3;
  const Json ratio_all = Ratio(P50(plan_ms), P50(ompl_ms_));
  Json om;
  om["planner"] = "RRTConnect (OMPL " PATHFORMER_OMPL_VERSION "), joint space, raw path";
  om["time_limit_s_per_segment"] = args.ompl_time_limit_s;
  om["seed"] = rt.oc.seed;
  om["validity"] = "CollisionChecker::InCollision (same model and padding), URDF joint limits";
  om["segments"] = ompl_segments_;
  om["success_rate"] = Rate(ompl_ok_, n_bench);
  om["ms"] = Summary(ompl_ms_);
  om["cpu_ms"] = Summary(ompl_cpu_ms_);
  om["ms_successful"] = Summary(ompl_ok_ms_);
  om["goal_ik_ms"] = Summary(goal_ik_ms_);
  om["failures"] = ompl_failures_;
  om["ours_full_plan_success_rate"] = Rate(fp.plan_ok(), n_bench);
  om["ours_full_plan_ms_p50"] = Summary(plan_ms).value("p50", 0.0);
  om["ours_over_ompl_p50"] = ratio_all;
  om["ours_over_ompl_p50_both_solved"] = Ratio(P50(paired_ours_ms_), P50(paired_ompl_ms_));
  om["both_solved"] = paired_ours_ms_.size();
  om["ours_with_astar_paths_over_ompl_p50"] = Ratio(P50(fp.astar_paths_ms()), P50(ompl_ms_));
  om["ratio_target"] = ratio_target;
  om["ours_warm_over_ompl_p50"] = Ratio(P50(fp.warm_ms()), P50(ompl_ms_));
  om["ours_warm_success_rate"] = Rate(fp.warm_ok(), n_bench);
  // The target (cold, every scene prefix encoded): time ratio and a success rate not below OMPL's.
  om["meets_target"] = ratio_all.is_number()
                           ? Json(ratio_all.get<double>() <= ratio_target && fp.plan_ok() >= ompl_ok_)
                           : Json(nullptr);
  om["simplified"] = {
      {"planner", "the same RRTConnect solutions shortened by OMPL's PathSimplifier (SimpleSetup::simplifySolution, "
                  "as MoveIt users get it), budget per segment " + std::to_string(rt.oc.simplify_time_s) + " s"},
      {"ms_successful", Summary(ompl_simplified_ms_)},
      {"simplify_ms", Summary(ompl_simplify_ms_)},
      {"ours_over_ompl_simplified_p50", Ratio(P50(plan_ms), P50(ompl_simplified_ms_))}};
  om["breakdown_ms_side_by_side"] = {
      {"source", "successful plans; ours: MotionPlanner's parts; OMPL: goal IK (selection), RRTConnect, the "
                 "collision checks inside it (and the simplifier), the simplifier, the runtime's timer on the "
                 "simplified path"},
      {"ours", fp.BreakdownJson()},
      {"ompl",
       {{"goal_ik", Summary(goal_ik_ms_)},
        {"rrtconnect", Summary(ompl_solve_ms_)},
        {"collision", Summary(ompl_collision_ms_)},
        {"simplify", Summary(ompl_simplify_ms_)},
        {"timing", Summary(ompl_timing_ms_)},
        {"states_checked", Summary(ompl_states_)},
        {"timing_failures", ompl_timing_failures_}}}};
  om["ours_p99_over_ompl_p50"] = Ratio(Percentile(plan_ms, 99.0), P50(ompl_ms_));
  peers["ompl_rrtconnect"] = om;
  peers["path_quality"] = quality_.ToJson();
  peers["path_quality"]["requests_note"] = "requests OMPL and all three smoothing variants of ours solved";
  peers["path_quality_without_smoothing"] = quality_unsmoothed_.ToJson();
  peers["path_quality_shortest_chain_smoothing"] = quality_shortest_.ToJson();
  peers["cost_growth"] = GrowthJson();
  return peers;
}

}  // namespace pathformer::bench
