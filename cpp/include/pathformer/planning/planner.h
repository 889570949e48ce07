// Lattice planning for the runtime: the model first, exact A* as the fallback.
//
// PlanLattice decodes with the policy; if the decoded path is not a success (valid, free, visits
// the waypoints in order and ends on the last one: it dead-ended, wandered until t_max or
// stopped early) and a retry decoder is given (the runtime: beam search after a failed greedy
// decode), the model decodes the request once more with it and a success is kept
// (used_retry = true: still the model's own path). Otherwise it keeps the model's path (of the
// decode that reached more waypoints) up to the last waypoint it reached (what follows is
// wandering) and plans the remaining waypoints with A*, reporting used_fallback = true. The
// model's own output stays in `decode` / `retry_decode`, so model-only metrics never see a
// fallback plan.
//
// Optionally (PlanLatticeOptions::detour_ratio > 0; off by default), a first path that succeeds
// but is a detour (longer than the L1 length through the waypoints by more than the options allow:
// geometry only, no planner cost) is decoded once more by the retry decoder as well, and the
// retry's path is the plan when it succeeds and is shorter (greedy decodes wander on ~6 % of D1
// requests by > 1.2x the expert; beam 5 on 0.2 %). Off by default: in the benchmark the shorter
// paths sent more plans to the joint-space last resort (README, performance).
#pragma once

#include <cstddef>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/planning/astar.h"
#include "pathformer/planning/lattice_decoder.h"

namespace pathformer {

struct PlanResult {
  std::vector<Cell> path;      // the plan to execute, start excluded
  bool used_fallback = false;  // path contains an A* part
  bool model_success = false;  // a decoder's path alone succeeded (the first or the retry)
  bool used_retry = false;     // the retry decoder ran (the first decode failed)
  bool detour_retry = false;   // the first decode succeeded as a detour and the retry decoder ran
  bool detour_retry_kept = false;  // ... and its shorter successful path is the plan
  int model_prefix_len = 0;    // cells of the model's path kept in `path`
  int waypoints_by_model = 0;  // waypoints the kept model prefix reaches
  DecodeResult decode;         // the decoder's own output (never contains fallback cells)
  DecodeResult retry_decode;   // the retry decoder's output, when used_retry
  double astar_ms = 0.0;
};

// The runtime's retry decoder after a failed greedy decode: a beam of `beam_width` with the
// model's exported defaults but the head's value (no rollouts: they cost ~80 ms a request and
// cannot draft), relative-threshold pruning (4 nats) and a speculative draft per row
// (the bench's "pruned speculative beam": a ~60-step path in ~7-8 ms, the exact beam ~23 ms).
// Stops at a dead end (LatticeDecoder::Config::stop_at_dead_end), as every planner beam.
LatticeDecoder::Config RetryBeamConfig(int beam_width);

// The wide beam: the head's value (no rollouts), kWideBeamWidth hypotheses pruned at
// kWideBeamPruneNats below the best live one, a speculative draft per row, stopped at a dead end.
// Width buys accuracy (every rule kept) and pruning buys the time back: far-behind hypotheses
// go, so the beam is often one or two rows whose drafts verify many moves a call (the unpruned
// speculative beam rarely advances: every child must follow its row's draft). Tuned on the seed-7
// corpus (docs/experiments.md); paths equal the one-token beam with the same width and pruning
// up to float rounding (lattice_decoder_draft_test). At most kWideBeamDraftTokens tokens a call:
// twelve rows of a full draft cost more than the calls they save (pathformer_bench decode.wide_beam*).
constexpr int kWideBeamWidth = 12;
constexpr double kWideBeamPruneNats = 8.0;
constexpr int kWideBeamDraftTokens = 48;  // LatticeDecoder::Config::beam_draft_tokens
LatticeDecoder::Config WideBeamConfig(int beam_width = kWideBeamWidth, double prune_nats = kWideBeamPruneNats);

// The runtime planner's first decoder: `mode` with the model's exported defaults (beam_width
// when kBeam) and the speculative greedy draft; a beam stops at a dead end (the planner falls
// back at once instead of decoding the beam's way back to t_max).
LatticeDecoder::Config RuntimeDecoderConfig(LatticeDecoder::Mode mode, int beam_width = 0);

struct PlanLatticeOptions {
  // A successful first path of n cells is a detour when n > detour_ratio * L1 + detour_extra_cells,
  // L1 = the L1 length from the start through the waypoints (a lower bound of every path). The
  // demo's first reach: 51 greedy cells for an L1 of 35. detour_ratio <= 0: never (the default;
  // 1.2 is the measured setting).
  double detour_ratio = 0.0;
  int detour_extra_cells = 2;
};

// L1 length (cells) from request.start through request.waypoints in order.
int WaypointL1Cells(const DecodeRequest& request);
// A path of `path_cells` cells (start excluded) is a detour for `request` under `options`.
bool IsDetour(const DecodeRequest& request, std::size_t path_cells, const PlanLatticeOptions& options);

// Errors: invalid requests (as LatticeDecoder::Decode), policy failures, and NoSolution when
// neither the model nor A* reaches the waypoints. `retry` may be null (no second decode).
Status PlanLattice(LatticeDecoder* decoder, AStarPlanner* astar, const DecodeRequest& request,
                   PlanResult* result, LatticeDecoder* retry = nullptr,
                   const PlanLatticeOptions& options = PlanLatticeOptions());

}  // namespace pathformer
