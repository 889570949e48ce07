#include "bench_decoders.h"

#include "pathformer/planning/path_metrics.h"

namespace pathformer::bench {
namespace {

double P50(const std::vector<double>& v) { return Percentile(v, 50.0); }

}  // namespace

Status DecoderComparison::Measure(BenchRuntime& rt, const LatticeSpec& L, const DecodeRequest& d, bool is_short,
                                  const std::string& id, DecodeResult* g_out, DecodeResult* b_out, bool* g_ok_out,
                                  bool* b_ok_out) {
  auto err = [&](const std::string& what, const Status& s) {
    return Status(s.code(), "trajectory " + id + ": " + what + s.ToString());
  };
  DecodeResult& g = *g_out;
  DecodeResult& b = *b_out;
  Status s;
  Stopwatch sw;
  if (!(s = rt.greedy->Decode(d, &g)).ok()) return err("greedy: ", s);
  const double g_cpu = sw.CpuMs();
  const bool g_ok = IsSuccessfulPath(d.start, g.path, d.waypoints, d.free, L);
  g_.Add(g, g_ok, is_short, g_cpu);
  DecodeResult gs;
  sw.Restart();
  if (!(s = rt.greedy_spec->Decode(d, &gs)).ok()) return err("speculative greedy: ", s);
  const double gs_cpu = sw.CpuMs();
  gs_.Add(gs, IsSuccessfulPath(d.start, gs.path, d.waypoints, d.free, L), is_short, gs_cpu);
  spec_same_path_ += gs.path == g.path && gs.terminated == g.terminated;
  DecodeResult gss;
  sw.Restart();
  if (!(s = rt.greedy_spec_straight->Decode(d, &gss)).ok()) return err("speculative greedy (straight): ", s);
  const double gss_cpu = sw.CpuMs();
  gss_.Add(gss, IsSuccessfulPath(d.start, gss.path, d.waypoints, d.free, L), is_short, gss_cpu);
  spec_straight_same_path_ += gss.path == g.path && gss.terminated == g.terminated;
  sw.Restart();
  if (!(s = rt.beam->Decode(d, &b)).ok()) return err("beam: ", s);
  const double b_cpu = sw.CpuMs();
  const bool b_ok = IsSuccessfulPath(d.start, b.path, d.waypoints, d.free, L);
  b_.Add(b, b_ok, is_short, b_cpu);
  {
    DecodeResult br;
    sw.Restart();
    if (!(s = rt.beam_rollout->Decode(d, &br)).ok()) return err("rollout beam: ", s);
    const double br_cpu = sw.CpuMs();
    br_.Add(br, IsSuccessfulPath(d.start, br.path, d.waypoints, d.free, L), is_short, br_cpu);
    br_rollout_calls_ += br.rollout_calls;
    br_leg_restarts_ += br.leg_restarts;
    DecodeResult rr;
    sw.Restart();
    if (!(s = rt.beam_rollout_ref->Decode(d, &rr)).ok()) return err("rollout beam, one move per call: ", s);
    const double rr_cpu = sw.CpuMs();
    brr_.Add(rr, IsSuccessfulPath(d.start, rr.path, d.waypoints, d.free, L), is_short, rr_cpu);
    brr_rollout_calls_ += rr.rollout_calls;
    br_same_ += br.path == rr.path && br.terminated == rr.terminated;
    DecodeResult rs;
    sw.Restart();
    if (!(s = rt.beam_rollout_shared->Decode(d, &rs)).ok()) return err("rollout beam, shared rollout rows: ", s);
    const double rs_cpu = sw.CpuMs();
    brs_.Add(rs, IsSuccessfulPath(d.start, rs.path, d.waypoints, d.free, L), is_short, rs_cpu);
    brs_rollout_calls_ += rs.rollout_calls;
    brs_same_ += rs.path == rr.path && rs.terminated == rr.terminated;
  }
  {
    struct Variant {
      LatticeDecoder* dec;
      DecodeSamples* samples;
      int* same;
      const char* name;
    };
    for (const Variant& v : {Variant{rt.beam_spec.get(), &bs_, &bs_same_, "speculative beam"},
                             Variant{rt.beam_pruned.get(), &bp_, &bp_same_, "pruned beam"},
                             Variant{rt.beam_pruned_spec.get(), &bps_, &bps_same_, "pruned speculative beam"},
                             Variant{rt.beam_pruned_spec_open.get(), &bpso_, &bpso_same_,
                                     "pruned speculative beam without the closed set"},
                             Variant{rt.beam_pruned_spec_fixed.get(), &bpsf_, &bpsf_same_,
                                     "pruned speculative beam, full draft every call"}}) {
      DecodeResult r;
      sw.Restart();
      if (!(s = v.dec->Decode(d, &r)).ok()) return err(std::string(v.name) + ": ", s);
      const double cpu_ms = sw.CpuMs();
      v.samples->Add(r, IsSuccessfulPath(d.start, r.path, d.waypoints, d.free, L), is_short, cpu_ms);
      *v.same += r.path == b.path && r.terminated == b.terminated;
    }
  }
  {  // The wide beam against its one-token reference (same width and pruning).
    DecodeResult w, wr;
    sw.Restart();
    if (!(s = rt.beam_wide->Decode(d, &w)).ok()) return err("wide beam: ", s);
    const double w_cpu = sw.CpuMs();
    bw_.Add(w, IsSuccessfulPath(d.start, w.path, d.waypoints, d.free, L), is_short, w_cpu);
    sw.Restart();
    if (!(s = rt.beam_wide_ref->Decode(d, &wr)).ok()) return err("wide beam, one token per call: ", s);
    const double wr_cpu = sw.CpuMs();
    bwr_.Add(wr, IsSuccessfulPath(d.start, wr.path, d.waypoints, d.free, L), is_short, wr_cpu);
    bw_same_ += w.path == wr.path && w.terminated == wr.terminated;
    DecodeResult wc;
    sw.Restart();
    if (!(s = rt.beam_wide_uncapped->Decode(d, &wc)).ok()) return err("wide beam, tokens uncapped: ", s);
    const double wc_cpu = sw.CpuMs();
    bwc_.Add(wc, IsSuccessfulPath(d.start, wc.path, d.waypoints, d.free, L), is_short, wc_cpu);
    bwc_same_ += wc.path == wr.path && wc.terminated == wr.terminated;
    bwf_.resize(rt.beam_wide_frontier.size());
    for (std::size_t k = 0; k < rt.beam_wide_frontier.size(); ++k) {
      DecodeResult f;
      sw.Restart();
      if (!(s = rt.beam_wide_frontier[k]->Decode(d, &f)).ok()) return err("wide beam frontier: ", s);
      const double f_cpu = sw.CpuMs();
      bwf_[k].Add(f, IsSuccessfulPath(d.start, f.path, d.waypoints, d.free, L), is_short, f_cpu);
    }
  }
  // Warm: the runtime's policy with the scene prefix of this map already cached (a decode over
  // it first), then the speculative greedy decode timed.
  {
    DecodeResult wr;
    if (!(s = rt.warm_decoder->Decode(d, &wr)).ok()) return err("warm: ", s);
    sw.Restart();
    if (!(s = rt.warm_decoder->Decode(d, &wr)).ok()) return err("warm: ", s);
    warm_decode_ms_.push_back(sw.WallMs());
    if (wr.path.size() >= 50 && wr.path.size() <= 70) warm_decode_60_ms_.push_back(wr.wall_ms);
    warm_reused_ += rt.warm_policy->prefix_reused() ? 1 : 0;
  }
  *g_ok_out = g_ok;
  *b_ok_out = b_ok;
  return Status::Ok();
}

Json DecoderComparison::ToJson(const BenchRuntime& rt, const Args& args, const KvTimings& kv_timings) const {
  Json dec;
  dec["beam_width"] = args.beam;  // of every decode.beam5* entry (--beam; the name keeps the default)
  dec["greedy"] = g_.ToJson();
  dec["greedy_speculative"] = gs_.ToJson();
  dec["greedy_speculative"]["draft"] = rt.sc.speculative_draft;
  dec["greedy_speculative"]["paths_identical_to_greedy"] = spec_same_path_;
  dec["greedy_speculative"]["speedup_p50_over_greedy"] = Ratio(P50(g_.traj_ms[0]), P50(gs_.traj_ms[0]));
  dec["greedy_speculative"]["draft_source"] = "manhattan";
  dec["greedy_speculative_straight"] = gss_.ToJson();
  dec["greedy_speculative_straight"]["draft"] = rt.ssc.speculative_draft;
  dec["greedy_speculative_straight"]["draft_source"] = "straight";
  dec["greedy_speculative_straight"]["paths_identical_to_greedy"] = spec_straight_same_path_;
  dec["greedy_speculative_warm"] = {
      {"source", "the runtime's policy with this map's scene prefix cached (decoded once before)"},
      {"prefix_reused", warm_reused_},
      {"trajectory_ms", Summary(warm_decode_ms_)},
      {"trajectory_ms_50_to_70_moves", Summary(warm_decode_60_ms_)}};
  dec["beam5"] = b_.ToJson();
  dec["beam5"]["rollout"] = false;
  dec["beam5_rollout"] = br_.ToJson();
  dec["beam5_rollout"]["rollout"] = rt.beam_rollout->rollout();
  dec["beam5_rollout"]["rollout_calls_per_request"] = br_.n > 0 ? static_cast<double>(br_rollout_calls_) / br_.n : 0.0;
  dec["beam5_rollout"]["leg_best"] = rt.beam_rollout->leg_best();
  dec["beam5_rollout"]["leg_restarts"] = br_leg_restarts_;
  dec["beam5_rollout"]["rollout_draft"] = rt.beam_rollout->config().rollout_speculative_draft;
  dec["beam5_rollout"]["paths_identical_to_one_move_rollouts"] = br_same_;
  dec["beam5_rollout"]["rollout_draft_rows"] = rt.beam_rollout->config().rollout_draft_rows;
  dec["beam5_rollout_shared_rows"] = brs_.ToJson();
  dec["beam5_rollout_shared_rows"]["rollout_draft_rows"] = rt.beam_rollout_shared->config().rollout_draft_rows;
  dec["beam5_rollout_shared_rows"]["rollout_calls_per_request"] =
      brs_.n > 0 ? static_cast<double>(brs_rollout_calls_) / brs_.n : 0.0;
  dec["beam5_rollout_shared_rows"]["paths_identical_to_one_move_rollouts"] = brs_same_;
  dec["beam5_rollout_one_move_per_call"] = brr_.ToJson();
  dec["beam5_rollout_one_move_per_call"]["rollout_calls_per_request"] =
      brr_.n > 0 ? static_cast<double>(brr_rollout_calls_) / brr_.n : 0.0;
  dec["beam5_speculative"] = bs_.ToJson();
  dec["beam5_speculative"]["draft"] = rt.bsc.beam_speculative_draft;
  dec["beam5_speculative"]["paths_identical_to_beam5"] = bs_same_;
  dec["wide_beam"] = bw_.ToJson();
  dec["wide_beam"]["beam_width"] = *rt.wbc.beam;
  dec["wide_beam"]["prune_nats"] = rt.wbc.beam_prune;
  dec["wide_beam"]["draft"] = rt.wbc.beam_speculative_draft;
  dec["wide_beam"]["paths_identical_to_one_token"] = bw_same_;
  dec["wide_beam_one_token_per_call"] = bwr_.ToJson();
  dec["wide_beam"]["tokens_per_call"] = rt.wbc.beam_draft_tokens;
  dec["wide_beam_tokens_uncapped"] = bwc_.ToJson();
  dec["wide_beam_tokens_uncapped"]["tokens_per_call"] = kWideCapTokens;
  dec["wide_beam_tokens_uncapped"]["paths_identical_to_one_token"] = bwc_same_;
  dec["wide_beam_frontier"] = Json::array();
  for (std::size_t k = 0; k < bwf_.size(); ++k) {
    Json f = bwf_[k].ToJson();
    f["beam_width"] = kWideFrontier[k].width;
    f["tokens_per_call"] = kWideFrontier[k].tokens;
    dec["wide_beam_frontier"].push_back(f);
  }
  dec["beam5_pruned"] = bp_.ToJson();
  dec["beam5_pruned"]["prune_nats"] = rt.bpc.beam_prune;
  dec["beam5_pruned"]["paths_identical_to_beam5"] = bp_same_;
  dec["beam5_pruned_speculative"] = bps_.ToJson();
  dec["beam5_pruned_speculative"]["prune_nats"] = rt.bpsc.beam_prune;
  dec["beam5_pruned_speculative"]["draft"] = rt.bpsc.beam_speculative_draft;
  dec["beam5_pruned_speculative"]["paths_identical_to_beam5"] = bps_same_;
  dec["beam5_pruned_speculative"]["adaptive_draft"] = rt.bpsc.beam_adaptive_draft;
  dec["beam5_pruned_speculative_full_draft"] = bpsf_.ToJson();
  dec["beam5_pruned_speculative_full_draft"]["adaptive_draft"] = false;
  dec["beam5_pruned_speculative_full_draft"]["paths_identical_to_beam5"] = bpsf_same_;
  dec["beam5_pruned_speculative_no_closed"] = bpso_.ToJson();
  dec["beam5_pruned_speculative_no_closed"]["closed"] = false;
  dec["beam5_pruned_speculative_no_closed"]["paths_identical_to_beam5"] = bpso_same_;
  dec["kv_cache"] = KvCacheJson(kv_timings, args.kv_reps);
  return dec;
}

}  // namespace pathformer::bench
