// Constraint-masked decoding of lattice paths with the PathFormer policy: greedy and beam search,
// behaving exactly like python_train/pathformer/decode.py (the reference; golden files pin it).
//
// Mask: move m is legal iff the neighbour is inside the lattice and free (free already excludes
// cells outside Omega and inflated obstacles); TERMINAL is legal only on the final waypoint with
// the final sub-goal active. The sub-goal advances as soon as the cell reaches it (task order).
// Beam search: candidates ordered by (key desc, beam index, action), key = logp - value_weight *
// max(remaining, 1) with `remaining` the model's remaining-steps estimate at the parent state
// (the value-guided beam; value_weight 0 = logp alone); a finished hypothesis scores
// logp / ((5 + L) / 6)^alpha - beta * (waypoints not reached) - value_weight * L; hypotheses
// cut at t_max are ranked with the same score. With turn_penalty > 0 every move that changes
// direction (not the first move of a leg, not TERMINAL) costs that many nats of logp. With select
// kShortest the beam stops at the first step where a hypothesis finishes and returns, of those,
// the fewest changes of direction, then the move sequence first in the kMoves order (BeamSelect);
// with merge it applies that rule at every step to hypotheses that reach the same state, with
// leg_stop to every leg (a leg's first finish drops that step's candidates still on the leg),
// with closed to every cell of a leg (a later arrival than the beam's first is dropped).
// Paths exclude the start cell.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"
#include "pathformer/planning/cell_filter.h"
#include "pathformer/policy/onnx_policy.h"

namespace pathformer {

// One decoding request. `free` is borrowed for the duration of Decode().
struct DecodeRequest {
  const std::vector<std::uint8_t>* free = nullptr;  // lattice.num_cells(), 1 = free, flat order
  Cell start{};
  std::vector<Cell> waypoints;  // the task graph's waypoints in execution order
  std::vector<int> phases;      // phase id (kPhaseNames) per waypoint
  int task = 0;                 // task id (kTaskNames)
  // Optional legality beyond `free` (the runtime's arm-aware mask): a move into a cell it refuses
  // is illegal. The model's input stays `free`. Null (the default; every evaluation): free alone.
  CellFilter* allowed = nullptr;
  // Greedy decodes only: > 0 stops after this many moves (a path not finished by then fails,
  // and the planner's A* completes it); 0 (the default; every evaluation): the decoder's t_max.
  int max_steps = 0;
};

struct DecodeResult {
  std::vector<Cell> path;   // decoded cells, start excluded
  bool terminated = false;  // stopped on TERMINAL (beam: the best hypothesis did)
  int steps = 0;            // policy steps run
  double wall_ms = 0.0;     // whole Decode() call
  double policy_ms = 0.0;   // inside OnnxPolicy::Step()
  std::vector<double> step_ms;  // per-step policy time, when Config::record_step_times
  int rollout_calls = 0;        // of `steps`: policy calls of the beam's rollouts (Config::rollout)
  int leg_restarts = 0;         // Config::leg_best: legs taken from a rollout's completion
};

// Index of the sub-goal to execute from `cell` (pathformer.data.advance_goal): skips the
// waypoints already reached, never past the last one.
int AdvanceGoal(const Cell& cell, int wp, const std::vector<Cell>& waypoints);

// Checks a request against the lattice (pathformer.decode.check_request): mask size, non-empty
// waypoints with one phase each, ids in range, start and waypoints inside the lattice and free.
Status CheckDecodeRequest(const DecodeRequest& request, const LatticeSpec& lattice);

class LatticeDecoder {
 public:
  enum class Mode { kGreedy, kBeam };
  struct Config {
    Mode mode = Mode::kBeam;
    // Unset fields take the model's exported decoder defaults (metadata "decode" / "t_max").
    std::optional<int> beam;
    std::optional<double> alpha;
    std::optional<double> beta;
    // Value-guided beam weight (see the top of this file); needs a graph with the `remaining`
    // output. Unset = the model's exported default.
    std::optional<double> value_weight;
    // Beam only: nats subtracted from a hypothesis' log-probability per change of direction
    // (pathformer.decode.DecodeConfig.turn_penalty). Unset = the model's exported default.
    std::optional<double> turn_penalty;
    // Beam only: which finished hypothesis is returned. Unset = the model's exported default.
    std::optional<BeamSelect> select;
    // Beam, select kShortest only: hypotheses that reach the same state (cell, arriving move,
    // sub-goal) at the same step keep one entry, the better-ranked one's key with the path the
    // selection rule prefers (fewer turns, then the move order) and its cache
    // (pathformer.decode.DecodeConfig.merge). Unset = the model's exported default when select
    // is kShortest, else off; true with kScore is an error.
    std::optional<bool> merge;
    // Beam, select kShortest only: each leg stops at its first finish: when a candidate reaches
    // a waypoint, that step's candidates still on the leg are dropped (they finish it later, and
    // the continuation from a waypoint is the same for all, so their paths are longer;
    // pathformer.decode.DecodeConfig.leg_stop). Unset = the model's default with kShortest.
    std::optional<bool> leg_stop;
    // Beam, with leg_stop only: a closed set per leg. A candidate that reaches a cell at a later
    // step than a candidate of an earlier step reached it on the same leg is dropped (every live
    // hypothesis started the leg at the same step, so a prefix of a shortest leg reaches each of
    // its cells first); when every candidate of a step is closed and none finished, the step
    // keeps them (pathformer.decode.DecodeConfig.closed). Unset = the model's default with
    // leg_stop; true without leg_stop is an error.
    std::optional<bool> closed;
    // Value-guided beam: the value of each live hypothesis is the cost (steps + the model's
    // exported rollout_turn_cost per change of direction) of the policy's own masked greedy
    // rollout from it to its sub-goal, TERMINAL never chosen, instead of the `remaining` head;
    // a child that takes its parent's rollout's first move keeps the rest of it, and a rollout
    // that meets a dead end or runs past the exported rollout_slack (factor x L1 + moves; or
    // t_max) leaves that state the head's value (pathformer.decode.DecodeConfig.rollout). The rollouts run on
    // a copy of the beam's rows (OnnxPolicy::SaveCache / RestoreCache). The speculative beam
    // does not apply with it (Beam() runs). Unset = the model's exported default; true needs
    // value_weight > 0.
    std::optional<bool> rollout;
    // Rollout only: logits charged per change of direction in its argmax (DecodeConfig.rollout_tau).
    // Unset = the model's exported default.
    std::optional<double> rollout_tau;
    // Rollout only: rollouts per state, the r-th starting with the r-th best legal move, then
    // greedy; the cheapest is the value (DecodeConfig.rollout_width). Unset = the model's default.
    std::optional<int> rollout_width;
    // Rollout beam with leg_stop (pathformer.decode DecodeConfig.leg_best): when a leg finishes,
    // the best completion of the leg that any rollout found (the state's path + its rollout) by
    // the selection rule replaces the beam if it beats every finisher: on the final leg it is the
    // answer, otherwise the beam restarts from it alone (its tokens re-fed from an empty cache).
    // Default: the model's exported choice, off without rollout or leg_stop.
    std::optional<bool> leg_best;
    std::optional<int> t_max;
    // Beam with closed, runtime only (the planner's beams: RuntimeDecoderConfig, RetryBeamConfig):
    // a step whose candidates are all closed (every one comes back to a cell of the leg: a dead
    // end) ends the decode on its live hypotheses, unterminated, instead of keeping the closed
    // candidates, and the planner's A* takes over at once. A beam that has come back on itself
    // rarely finishes before t_max: in the bench's full plans, the beam retries after the two
    // greedy decodes that looped ran ~0.4 s to t_max. Off (the default, as in the evaluators,
    // whose model-alone metrics are the Python decoder's) = closed's fallback above.
    bool stop_at_dead_end = false;
    bool use_mask = true;            // false = validity ablation (greedy only, raw argmax)
    bool record_step_times = false;  // fill DecodeResult::step_ms
    // Greedy only: draft up to this many moves ahead (the previous move repeated while it is
    // legal and still closes the gap to the sub-goal on its axis) and verify them with one
    // multi-token policy call; the longest prefix that the masked argmax agrees with is kept.
    // Exact: every kept move is the masked argmax of its own state, so the path equals plain
    // greedy up to float rounding between one-token and multi-token calls (near-ties aside).
    // 0 = one token per call. Capped by the policy's max_tokens_per_step - 1. Why 16
    // (`pathformer_bench --draft D`, five alternated runs each): policy calls per
    // request 5.54 / 4.74 / 4.33 / 3.97 at D = 12 / 16 / 20 / 24, greedy 60-step p50 median 3.65 /
    // 3.52 / 3.42 / 3.41 ms, but the planner's speculative beam (the same draft) 6.07 / 5.86 /
    // 6.49 / 6.56 ms: longer drafts end fewer calls at the draft's length and waste more tokens
    // after a rejected move, so the greedy gain flattens while the beam's B rows pay for the tail.
    // Side by side with --draft 12 (three alternated runs each): greedy 60-step 3.34-3.56 vs
    // 3.33-3.54 ms (even), the speculative beam 5.52-5.72 vs 5.75-5.90 ms, paths identical.
    int speculative_draft = 16;
    // Where the drafted moves come from. kStraight: the previous move repeated (above).
    // kManhattan: the expert's free-space path (pathformer.expert: fewest turns, ties by the move
    // priority +z, +x, -x, +y, -y, -z): keep the heading while it closes the gap on its axis,
    // else turn to the first move in priority order that closes a gap, while cells are free.
    // Either way the kept moves are the model's own masked argmax (the draft only decides how
    // many are verified per call), so the path is the same; a better draft means fewer calls.
    // (A shortest A* path as the draft was measured worse: its tie-breaks differ from the
    // model's, 19.1 calls per request vs 11.6 for kStraight.)
    enum class DraftSource { kStraight, kManhattan };
    DraftSource draft_source = DraftSource::kManhattan;
    // Beam only: drop live hypotheses whose log-probability is more than beam_prune below the
    // best live one (relative-threshold pruning, pathformer.decode.DecodeConfig.prune; 0 = the
    // exact beam). Fewer rows per call; the result differs from the exact beam only when a
    // hypothesis that far behind would have won.
    double beam_prune = 0.0;
    // Beam only: each live row also feeds up to this many drafted moves (kManhattan) in the same
    // call; the beam then advances through the computed logits while every selected hypothesis
    // is its parent row's drafted continuation, and calls again at the first one that is not
    // (the cache is cut back to the true tokens and reordered by parent). Exact: the same
    // hypotheses as one token per call, up to float rounding. 0 = one token per call.
    int beam_speculative_draft = 0;
    // Speculative beam: the next call drafts at most twice the moves the last call advanced (and
    // at least one) per row, up to beam_speculative_draft: where a row's selected child keeps
    // leaving the draft (detours, clutter) a call feeds a few tokens per row instead of the full
    // draft, whose unused tail costs ~30 us a token for each of the B rows. The decoded paths do
    // not depend on it (every kept move is the model's own). false = the full draft every call.
    // (The same rule for the one-row speculative greedy was measured slower at the 60-step p50,
    // 3.29-3.84 vs 2.87-3.57 ms, for 5.91 calls against 5.46, so greedy drafts in full.)
    bool beam_adaptive_draft = true;
    // Speculative beam: at most this many tokens per call over all rows (rows x (1 + draft));
    // a wide beam whose rows spread drafts fewer moves per row instead of paying every row's
    // full draft. At least one drafted move per row. 0 = no cap. Paths do not depend on it.
    int beam_draft_tokens = 0;
    // Rollout beam only: each rollout verifies up to this many drafted moves (kManhattan) per
    // policy call instead of one move per call, and the rollout_width passes of all the states
    // that need one run as rows of the same calls (as many as the policy's max_batch holds).
    // Exact: every kept move is the rollout's own masked argmax of its state, so the rollouts,
    // values, completions and paths are those of one token per call up to float rounding between
    // one-token and multi-token calls. Rows share the cache's length, so after a call every row
    // keeps the tokens all rows verified and re-feeds its further verified ones with its next
    // draft. 0 = one token per call (the reference). Capped by max_tokens_per_step - 1.
    int rollout_speculative_draft = 16;
    // Drafted rollouts: rows per call (the rest wait for the next call group). Rows of one call
    // share the cache's length, so the row that verifies the fewest moves holds the others back;
    // 1 = every rollout verified on its own. Capped by the policy's max_batch.
    int rollout_draft_rows = 1;
  };

  // `policy` is borrowed and must outlive the decoder. Its max_batch must cover the beam width
  // and its max_steps the decoder's t_max; violations are reported by Decode().
  LatticeDecoder(OnnxPolicy* policy, const Config& config);

  Status Decode(const DecodeRequest& request, DecodeResult* result);

  int beam() const { return beam_; }
  int t_max() const { return t_max_; }
  BeamSelect select() const { return select_; }
  bool merge() const { return merge_; }
  bool leg_stop() const { return leg_stop_; }
  bool closed() const { return closed_; }
  double value_weight() const { return value_weight_; }
  double turn_penalty() const { return turn_penalty_; }
  bool rollout() const { return rollout_; }
  double rollout_tau() const { return rollout_tau_; }
  int rollout_width() const { return rollout_width_; }
  bool leg_best() const { return leg_best_; }
  double rollout_turn_cost() const { return rollout_turn_cost_; }
  const Config& config() const { return config_; }

 private:
  // A hypothesis; its path is the chain of nodes ending at `node` (-1 = empty path).
  struct Hyp {
    Cell cell;
    int wp;
    int prev;
    double logp;
    int node;
    int len;
    double key = 0.0;  // beam rank key when it was selected (pruning compares keys)
    int turns = 0;     // changes of direction within each leg (BeamSelect::kShortest)
    bool fresh = true; // the next move starts a leg (start, or cell reached a waypoint): no turn
    // rollout: its greedy rollout's moves are ro_moves_[ro_span_[ro][0] + ro_pos, ro_span_[ro][1]);
    // kRolloutUnknown before one ran, kRolloutFailed when it failed (the head's value).
    int ro = -1;
    int ro_pos = 0;
    // Drafted rollouts: ro_alt, a successful pass of this state other than the best (a span of
    // ro_span_, or -1); ro_reuse, the parent's such pass that this state's move began (-1: none),
    // whose rest is this state's first pass (greedy from the same history).
    int ro_alt = -1;
    int ro_reuse = -1;
  };
  static constexpr int kRolloutUnknown = -1;
  static constexpr int kRolloutFailed = -2;
  struct Node {
    Cell cell;
    int parent;
    int move;  // the move that reached cell
  };
  struct Candidate {
    double score;  // the rank key
    int beam;
    int action;
    double logp;
  };
  struct Finished {
    double score;
    Hyp hyp;
  };

  Status Greedy(const DecodeRequest& req, DecodeResult* result);
  Status GreedySpeculative(const DecodeRequest& req, DecodeResult* result);
  // Masked argmax over one row of logits (np.argmax: first maximum; 0 when all are -inf).
  void SetValueTails(const DecodeRequest& req);
  static int MaskedArgmax(const float* logits, const bool legal[kNumLogits]);
  Status Beam(const DecodeRequest& req, DecodeResult* result);
  Status BeamSpeculative(const DecodeRequest& req, DecodeResult* result);
  // One beam step over live_ given each hypothesis' logits row (logit_row[i] * kNumLogits into
  // logits_, remaining estimate remaining_[logit_row[i]]): fills cand_, next_live_ (pruned by
  // beam_prune), parents_, finished_.
  // kEnd: next_live_ becomes live; kEndKeep: live_ stays (no candidates, or stop_at_dead_end)
  enum { kContinue = 0, kEnd = 1, kEndKeep = 2 };
  int BeamExpand(const DecodeRequest& req, const int* logit_row);
  void SelectBest(const DecodeRequest& req, DecodeResult* result);
  // rollout: overwrites remaining_[i] of every live_[i] with its rollout's cost, running the
  // rollouts it lacks (one batched policy call per move) from this step's logits and cache.
  Status RolloutValues(const DecodeRequest& req, int t, DecodeResult* result);
  // Config::rollout_speculative_draft: the passes rank_begin..rank_end-1 of every ro_rows_ state
  // as rows of drafted multi-token calls, from this step's logits and the cache (which it leaves
  // holding the rollouts' rows); pass r of state j ends in sro_moves_[(r - rank_begin) * n + j]
  // (n = ro_rows_.size()), or sro_status_ kRowFailed.
  Status RolloutPassesDrafted(const DecodeRequest& req, int t, int rank_begin, int rank_end,
                              DecodeResult* result);
  // rollout: the child of h by `move` on sub-goal wp keeps the rest of h's rollout when that is
  // the rollout's first move and the child is still on the leg (pathformer.decode._child_ro).
  void InheritRollout(const Hyp& h, int move, int wp, Hyp* child) const;
  double RolloutCost(const Hyp& h) const;
  // Steps + rollout_turn_cost_ per change of direction of n moves after heading prev.
  double MovesCost(int prev, const int* moves, int n) const;
  // leg_best: offers h's path + the rollout `future` (moves to h's sub-goal) as the leg's
  // completion; kept when it comes first by (length, turns, moves).
  void OfferCompletion(const Hyp& h, const std::vector<int>& future);
  // leg_best: whether the kept completion comes before h's path by (length, turns, moves).
  bool CompletionBefore(const Hyp& h);
  // leg_best, after a step's expansion: kLegNone (go on), kLegAnswer (the completion is the
  // path: result filled), kLegRestart (live_ is the completion alone, its tokens re-fed; the
  // next step is *t + 1).
  enum { kLegNone = 0, kLegAnswer = 1, kLegRestart = 2 };
  Status LegBest(const DecodeRequest& req, int* t, DecodeResult* result, int* outcome);
  // One policy call: rows as a batch of one token each at step t, or (as_tokens) as consecutive
  // tokens of a single row at steps t, t + 1, ...
  Status RunStep(const DecodeRequest& req, const std::vector<Hyp>& rows, int t, bool as_tokens,
                 DecodeResult* result);
  // legal[m] for the six moves from `cell` (in bounds and free); legal[kTerminal] = false.
  void MoveMask(const DecodeRequest& req, const Cell& cell, bool legal[kNumLogits]) const;
  // MoveMask of h's cell, with TERMINAL legal only at the final waypoint.
  void Legal(const DecodeRequest& req, const Hyp& h, bool legal[kNumLogits]) const;
  // The step token of hypothesis/draft state h at step t.
  void FillFeatures(const DecodeRequest& req, const Hyp& h, int t, StepFeatures* f) const;
  bool AtFinal(const DecodeRequest& req, const Hyp& h) const;
  double FinalScore(const DecodeRequest& req, const Hyp& h) const;
  void ExtractPath(int node, int len, std::vector<Cell>* path) const;
  // True when the path of finished hypothesis a comes before b in the kMoves order (the first
  // differing move has the lower index); equal lengths. Uses moves_a_ / moves_b_.
  bool MovesBefore(const Hyp& a, const Hyp& b);
  // The same for the path of h extended by `move` against b (b.len == h.len + 1).
  bool ExtendedMovesBefore(const Hyp& h, int move, const Hyp& b);
  // The `len` moves of the path ending at `node`, first move first.
  void CollectMoves(int node, int len, std::vector<int>* moves) const;

  OnnxPolicy* policy_;
  Config config_;
  LatticeSpec lattice_;
  int beam_ = 5;
  double alpha_ = 0.0;
  double beta_ = 5.0;
  double beam_prune_ = 0.0;
  double value_weight_ = 0.0;
  double turn_penalty_ = 0.0;
  bool rollout_ = false;
  bool leg_best_ = false;
  double rollout_tau_ = 0.0;
  int rollout_width_ = 1;
  double rollout_turn_cost_ = 0.0;
  BeamSelect select_ = BeamSelect::kScore;
  bool merge_ = false;
  bool leg_stop_ = false;
  bool closed_ = false;
  int t_max_ = 256;
  // Workspace, reserved once for beam_ rows and t_max_ steps.
  std::vector<Hyp> live_, next_live_;
  std::vector<Node> nodes_;
  std::vector<Candidate> cand_;
  std::vector<Finished> finished_;
  std::vector<int> parents_;
  std::vector<int> moves_a_, moves_b_;  // MovesBefore, reserved for t_max_ moves
  std::vector<StepFeatures> feeds_;
  std::vector<float> logits_;
  std::vector<float> remaining_;  // per fed token, filled when value_weight_ > 0
  std::vector<double> value_tail_;  // per waypoint: added to remaining_ (SetValueTails)
  // Where a policy call writes the remaining estimates: only the value-guided beam reads them.
  float* RemainingOut() { return value_weight_ > 0.0 ? remaining_.data() : nullptr; }
  std::vector<Hyp> draft_;  // speculative greedy: the states of the drafted tokens
  int draft_max_ = 0;
  int beam_draft_max_ = 0;
  // Speculative beam: row i's tokens at [i * (beam_draft_max_ + 1), ...), their count, the row
  // of each live hypothesis in the current call, and the rows of the next live set.
  std::vector<Hyp> row_tokens_;
  std::vector<int> row_len_, cur_row_, next_row_, row_parents_;
  std::vector<int> logit_row_;
  // closed: per flat cell, the decode that wrote the entry (decode_id_), the sub-goal of its leg
  // and the first step a candidate reached the cell on that leg. All live hypotheses are on one
  // leg (leg_stop), the furthest reached, so an entry of another decode or leg is simply stale.
  struct Reached {
    std::uint32_t decode = 0;
    int wp = -1;
    int step = 0;
  };
  std::vector<Reached> reached_;
  std::uint32_t decode_id_ = 0;
  // True when `cell` on leg `wp` was first reached before `step`; else records step if first.
  bool ReachedBefore(const Cell& cell, int wp, int step);
  // A new decode (closed): marks the start cell on its leg at step 0.
  void ResetReached(const Cell& start, int wp, int step = 0);
  std::vector<Candidate> closed_cand_;
  // rollout workspace: every rollout of the decode, moves end to end, and its [begin, end);
  // per rollout row: its live index, moves so far, cell, heading, limit and policy feeds / logits.
  std::vector<int> ro_moves_;
  std::vector<std::array<int, 2>> ro_span_;
  std::vector<int> ro_rows_, ro_active_, ro_next_, ro_keep_, ro_limit_, ro_head_;
  std::vector<Cell> ro_cell_;
  std::vector<std::vector<int>> ro_future_;
  std::vector<bool> ro_failed_;
  std::vector<double> ro_best_cost_;       // per rollout row: the cheapest pass's cost (inf: none)
  std::vector<std::vector<int>> ro_best_;  // and its moves
  std::vector<std::vector<int>> ro_alt_;   // drafted: another successful pass (Hyp::ro_alt)
  std::vector<int> ro_reuse_row_;          // drafted: per rollout row, Hyp::ro_reuse when it fits
  std::vector<StepFeatures> ro_feeds_;
  std::vector<float> ro_logits_;
  OnnxPolicy::CacheSnapshot ro_snapshot_;
  // Drafted rollouts, per row q of a call group: the moves decided so far and the cells they
  // reach, the drafted moves of the current call, its status, limit and verified tokens.
  enum { kRowActive = 0, kRowDone = 1, kRowFailed = 2 };
  int rollout_draft_max_ = 0;
  int rollout_draft_rows_ = 1;
  std::vector<std::vector<int>> sro_moves_, sro_draft_;
  std::vector<std::vector<Cell>> sro_cells_;
  std::vector<int> sro_status_, sro_limit_, sro_room_, sro_ntok_, sro_true_, sro_active_, sro_keep_, sro_parents_;
  std::vector<StepFeatures> sro_feeds_;
  std::vector<float> sro_logits_;
  // Append to *draft (after its first entry, the current state) up to max_moves drafted moves.
  void DraftStraight(const DecodeRequest& req, int t, int max_moves, std::vector<Hyp>* draft) const;
  void DraftManhattan(const DecodeRequest& req, int t, int max_moves, std::vector<Hyp>* draft) const;
  // leg_best: the current leg's best rollout completion (valid): the path of node lb_node_
  // (lb_prefix_len_ moves) + lb_future_, lb_len_ moves in all, lb_turns_ turns, lb_moves_ all
  // its moves; re-feed buffers of max_tokens_per_step tokens.
  bool lb_valid_ = false;
  int lb_node_ = -1, lb_prefix_len_ = 0, lb_len_ = 0, lb_turns_ = 0;
  std::vector<int> lb_future_, lb_moves_, lb_try_;
  std::vector<StepFeatures> lb_feeds_;
  std::vector<float> lb_logits_;
};

}  // namespace pathformer
