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

Status PeerComparison::MeasureOmpl(BenchRuntime& rt, const Selected& sel, const std::string& id, bool planned,
                                   double plan_ms) {
  goal_ik_ms_.push_back(sel.goal_ik_ms);
  OmplPeer::Result orr;
  const Status s = rt.ompl->Solve(sel.q_chain, &orr);
  if (!s.ok()) return Status(s.code(), "trajectory " + id + ": " + s.ToString());
  ompl_ms_.push_back(orr.wall_ms);
  ompl_cpu_ms_.push_back(orr.cpu_ms);
  ompl_segments_ += orr.segments_planned;
  if (orr.success) {
    ++ompl_ok_;
    ompl_ok_ms_.push_back(orr.wall_ms);
    if (planned) {
      paired_ours_ms_.push_back(plan_ms);
      paired_ompl_ms_.push_back(orr.wall_ms);
    }
  } else {
    ++ompl_failures_[orr.failure];
  }
  return Status::Ok();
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
  peers["ompl_rrtconnect"] = om;
  return peers;
}

}  // namespace pathformer::bench
