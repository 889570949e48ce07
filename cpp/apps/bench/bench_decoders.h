// pathformer_bench: the decoder comparison. Per request, every model-alone decoder of the
// runtime (greedy one token per call, speculative with both draft sources, the beam and its
// speculative / pruned / closed-set variants against the exact beam, the exported default's
// rollout beam) and the warm speculative greedy decode (scene prefix cached); the report's
// "decode" section.
#pragma once

#include <string>
#include <vector>

#include "bench_decode_samples.h"
#include "bench_micro.h"
#include "bench_runtime.h"

namespace pathformer::bench {

class DecoderComparison {
 public:
  // Decodes d with every decoder (timed one after the other); *greedy and *beam get the
  // one-token greedy and exact beam results (the A* peer compares their lengths).
  Status Measure(BenchRuntime& rt, const LatticeSpec& L, const DecodeRequest& d, bool is_short,
                 const std::string& id, DecodeResult* greedy, DecodeResult* beam, bool* greedy_ok, bool* beam_ok);
  // The "decode" section (kv: the KV-cache step timing, its own measurement).
  Json ToJson(const BenchRuntime& rt, const Args& args, const KvTimings& kv) const;

  const DecodeSamples& greedy() const { return g_; }
  const DecodeSamples& beam() const { return b_; }

 private:
  DecodeSamples g_, gs_, gss_, b_, bs_, bp_, bps_, bpso_, bpsf_;
  DecodeSamples br_;  // the rollout beam (the exported default)
  long br_rollout_calls_ = 0, br_leg_restarts_ = 0;
  DecodeSamples brr_;  // the same with one rollout move per policy call (the reference)
  long brr_rollout_calls_ = 0;
  int br_same_ = 0;  // requests where the two return the same path
  DecodeSamples brs_;  // drafted, every pass of a step as rows of shared calls
  long brs_rollout_calls_ = 0;
  int brs_same_ = 0;
  int bs_same_ = 0, bp_same_ = 0, bps_same_ = 0;  // beam variants: paths identical to the exact beam
  int bpso_same_ = 0, bpsf_same_ = 0;
  DecodeSamples bw_, bwr_, bwc_;  // bwc_: tokens per call not capped  // the wide beam, speculative and one token per call
  int bwc_same_ = 0;
  int bw_same_ = 0;         // requests where the two return the same path
  std::vector<DecodeSamples> bwf_;  // the frontier (BenchRuntime::beam_wide_frontier)
  int spec_same_path_ = 0;  // speculative greedy paths identical to one-token greedy
  int spec_straight_same_path_ = 0;
  std::vector<double> warm_decode_ms_, warm_decode_60_ms_;
  int warm_reused_ = 0;
};

}  // namespace pathformer::bench
