#include "pathformer/planning/lattice_decoder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace pathformer {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

Cell Neighbour(const Cell& c, int move) {
  return {c[0] + kMoves[move][0], c[1] + kMoves[move][1], c[2] + kMoves[move][2]};
}

std::string CellStr(const Cell& c) {
  return "[" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) +
         "]";
}

}  // namespace

int AdvanceGoal(const Cell& cell, int wp, const std::vector<Cell>& waypoints) {
  const int last = static_cast<int>(waypoints.size()) - 1;
  while (wp < last && cell == waypoints[wp]) ++wp;
  return wp;
}

Status CheckDecodeRequest(const DecodeRequest& req, const LatticeSpec& lattice) {
  if (req.free == nullptr) return InvalidArgument("request has no free mask");
  if (static_cast<int>(req.free->size()) != lattice.num_cells()) {
    return InvalidArgument("free mask has " + std::to_string(req.free->size()) +
                           " cells, the model's lattice has " +
                           std::to_string(lattice.num_cells()));
  }
  if (req.waypoints.empty()) return InvalidArgument("request has no waypoints");
  if (req.phases.size() != req.waypoints.size()) {
    return InvalidArgument("request has " + std::to_string(req.phases.size()) + " phases for " +
                           std::to_string(req.waypoints.size()) + " waypoints");
  }
  for (int p : req.phases) {
    if (p < 0 || p >= static_cast<int>(kPhaseNames.size())) {
      return InvalidArgument("phase id " + std::to_string(p) + " is not a known phase");
    }
  }
  if (req.task < 0 || req.task >= static_cast<int>(kTaskNames.size())) {
    return InvalidArgument("task id " + std::to_string(req.task) + " is not a known task");
  }
  auto check = [&](const std::string& name, const Cell& c) -> Status {
    if (!lattice.in_bounds(c)) return OutOfRange(name + " " + CellStr(c) + " is outside the lattice");
    if (!(*req.free)[lattice.flat(c)]) {
      return OutOfRange(name + " " + CellStr(c) +
                        " is not a free cell of the workspace (outside Omega or blocked)");
    }
    return Status::Ok();
  };
  Status s = check("start", req.start);
  for (std::size_t i = 0; s.ok() && i < req.waypoints.size(); ++i) {
    s = check("waypoint " + std::to_string(i), req.waypoints[i]);
  }
  return s;
}

LatticeDecoder::LatticeDecoder(OnnxPolicy* policy, const Config& config)
    : policy_(policy), config_(config) {
  if (policy_ != nullptr) {
    const PolicyModelInfo& mi = policy_->info();
    lattice_ = mi.lattice;
    beam_ = config.beam.value_or(mi.decode.beam);
    alpha_ = config.alpha.value_or(mi.decode.alpha);
    beta_ = config.beta.value_or(mi.decode.beta);
    value_weight_ = config.value_weight.value_or(mi.decode.value_weight);
    turn_penalty_ = config.turn_penalty.value_or(mi.decode.turn_penalty);
    select_ = config.select.value_or(mi.decode.select);
    merge_ = config.merge.value_or(mi.decode.merge && select_ == BeamSelect::kShortest);
    leg_stop_ = config.leg_stop.value_or(mi.decode.leg_stop && select_ == BeamSelect::kShortest);
    closed_ = config.closed.value_or(mi.decode.closed && leg_stop_);
    dominance_ = config.dominance.value_or(mi.decode.dominance && merge_);
    rollout_ = config.rollout.value_or(mi.decode.rollout && value_weight_ > 0.0);
    rollout_tau_ = config.rollout_tau.value_or(mi.decode.rollout_tau);
    rollout_width_ = config.rollout_width.value_or(mi.decode.rollout_width);
    rollout_turn_cost_ = mi.decode.rollout_turn_cost;
    leg_best_ = config.leg_best.value_or(mi.decode.leg_best && rollout_ && leg_stop_);
    t_max_ = config.t_max.value_or(mi.t_max);
  }
  if (config.mode == Mode::kGreedy) {
    beam_ = 1;
    value_weight_ = 0.0;  // greedy takes the argmax; the value term only ranks beam rows
    turn_penalty_ = 0.0;
    merge_ = false;
    leg_stop_ = false;
    closed_ = false;
    dominance_ = false;
    rollout_ = false;
    leg_best_ = false;
  }
  if (closed_) reached_.resize(static_cast<std::size_t>(lattice_.num_cells()));
  const std::size_t b = std::max(beam_, 1);
  const std::size_t t = std::max(t_max_, 1);
  live_.reserve(b);
  next_live_.reserve(b);
  // A step adds at most one node per kept hypothesis, or with dominance (whose drops free slots
  // again) one per candidate.
  // leg_best: a restart adds the nodes of its rollout's moves, at most t_max_ in a decode.
  nodes_.reserve((dominance_ ? b * kNumLogits : b) * t + 1 + (leg_best_ ? t : 0));
  cand_.reserve(b * kNumLogits);
  closed_cand_.reserve(b * kNumLogits);
  finished_.reserve(b * t + 1);
  parents_.reserve(b);
  moves_a_.reserve(t);
  moves_b_.reserve(t);
  moves_c_.reserve(t);
  if (config.mode == Mode::kGreedy && config.use_mask && policy_ != nullptr) {
    draft_max_ = std::max(0, std::min(config.speculative_draft,
                                      policy_->config().max_tokens_per_step - 1));
  }
  if (config.mode == Mode::kBeam && policy_ != nullptr) {
    beam_draft_max_ = std::max(0, std::min(config.beam_speculative_draft,
                                           policy_->config().max_tokens_per_step - 1));
  }
  beam_prune_ = std::max(0.0, config.beam_prune);
  const std::size_t rows = std::max<std::size_t>(b * (beam_draft_max_ + 1), draft_max_ + 1);
  feeds_.resize(rows);
  logits_.resize(rows * kNumLogits);
  remaining_.resize(rows);
  value_tail_.reserve(16);  // waypoints per task (more only allocates once)
  draft_.reserve(std::max(draft_max_, beam_draft_max_) + 1);
  row_tokens_.resize(b * (beam_draft_max_ + 1));
  row_len_.resize(b);
  cur_row_.resize(b);
  next_row_.resize(b);
  row_parents_.resize(b);
  logit_row_.resize(b);
  if (rollout_) {
    ro_rows_.reserve(b);
    ro_active_.reserve(b);
    ro_next_.reserve(b);
    ro_keep_.reserve(b);
    ro_limit_.resize(b);
    ro_head_.resize(b);
    ro_cell_.resize(b);
    ro_future_.resize(b);
    for (auto& f : ro_future_) f.reserve(t);
    ro_failed_.resize(b);
    ro_best_cost_.resize(b);
    ro_best_.resize(b);
    for (auto& f : ro_best_) f.reserve(t);
    ro_feeds_.resize(b);
    ro_logits_.resize(b * kNumLogits);
    ro_span_.reserve(b * t);
    ro_moves_.reserve(b * t * 4);
  }
  if (leg_best_ && policy_ != nullptr) {
    lb_future_.reserve(t);
    lb_moves_.reserve(t);
    lb_try_.reserve(t);
    lb_feeds_.resize(policy_->config().max_tokens_per_step);
    lb_logits_.resize(static_cast<std::size_t>(policy_->config().max_tokens_per_step) * kNumLogits);
  }
}

void LatticeDecoder::SetValueTails(const DecodeRequest& req) {
  // pathformer.decode.value_tails: 0 for a "total" head; for a "subgoal" head the L1 lengths of
  // the legs after sub-goal k (a geometric bound from the request, no planner cost).
  const std::size_t n = req.waypoints.size();
  value_tail_.assign(n, 0.0);
  if (n < 2 || policy_ == nullptr || !policy_->info().remaining_to_subgoal) return;
  for (std::size_t k = n - 1; k-- > 0;) {
    const Cell& a = req.waypoints[k];
    const Cell& b = req.waypoints[k + 1];
    value_tail_[k] = value_tail_[k + 1] + std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]);
  }
}

int LatticeDecoder::MaskedArgmax(const float* logits, const bool legal[kNumLogits]) {
  int a = 0;
  double best = -std::numeric_limits<double>::infinity();
  for (int m = 0; m < kNumLogits; ++m) {
    const double z = legal[m] ? static_cast<double>(logits[m]) : -std::numeric_limits<double>::infinity();
    if (z > best) {
      best = z;
      a = m;
    }
  }
  return a;
}

bool LatticeDecoder::AtFinal(const DecodeRequest& req, const Hyp& h) const {
  const int last = static_cast<int>(req.waypoints.size()) - 1;
  return h.wp == last && h.cell == req.waypoints[last];
}

void LatticeDecoder::MoveMask(const DecodeRequest& req, const Cell& cell, bool legal[kNumLogits]) const {
  for (int m = 0; m < kNumMoves; ++m) {
    const Cell v = Neighbour(cell, m);
    legal[m] = lattice_.in_bounds(v) && (*req.free)[lattice_.flat(v)] != 0;
  }
  legal[kTerminal] = false;
}

void LatticeDecoder::Legal(const DecodeRequest& req, const Hyp& h, bool legal[kNumLogits]) const {
  MoveMask(req, h.cell, legal);
  legal[kTerminal] = AtFinal(req, h);
}

double LatticeDecoder::FinalScore(const DecodeRequest& req, const Hyp& h) const {
  const int missing = static_cast<int>(req.waypoints.size()) - h.wp - (AtFinal(req, h) ? 1 : 0);
  const double lp = std::pow((5.0 + h.len) / 6.0, alpha_);
  return h.logp / lp - beta_ * missing - value_weight_ * h.len;
}

void LatticeDecoder::CollectMoves(int node, int len, std::vector<int>* moves) const {
  moves->assign(len, 0);
  for (int i = len - 1; i >= 0; --i) {
    (*moves)[i] = nodes_[node].move;
    node = nodes_[node].parent;
  }
}

bool LatticeDecoder::MovesBefore(const Hyp& a, const Hyp& b) {
  CollectMoves(a.node, a.len, &moves_a_);
  CollectMoves(b.node, b.len, &moves_b_);
  return std::lexicographical_compare(moves_a_.begin(), moves_a_.end(), moves_b_.begin(), moves_b_.end());
}

bool LatticeDecoder::ExtendedMovesBefore(const Hyp& h, int move, const Hyp& b) {
  CollectMoves(h.node, h.len, &moves_a_);
  moves_a_.push_back(move);  // within the t_max reserved: h.len < t_max
  CollectMoves(b.node, b.len, &moves_b_);
  return std::lexicographical_compare(moves_a_.begin(), moves_a_.end(), moves_b_.begin(), moves_b_.end());
}

bool LatticeDecoder::Dominates(int turns_a, const std::vector<int>& moves_a, bool fresh_a, bool same_move,
                               int turns_b, const std::vector<int>& moves_b, bool fresh_b) {
  // Same continuations (same arriving move, or both starting a leg): fewer turns, then the move
  // order. Otherwise a's rest of the leg costs at most one turn more than b's can, so a needs two
  // fewer turns, or one fewer and the earlier moves (distinct paths: the order is strict).
  const bool before = std::lexicographical_compare(moves_a.begin(), moves_a.end(), moves_b.begin(), moves_b.end());
  if (same_move || (fresh_a && fresh_b)) return turns_a < turns_b || (turns_a == turns_b && before);
  return turns_a + 1 < turns_b || (turns_a + 1 == turns_b && before);
}

void LatticeDecoder::ExtractPath(int node, int len, std::vector<Cell>* path) const {
  path->assign(len, Cell{});
  for (int i = len - 1; i >= 0; --i) {
    (*path)[i] = nodes_[node].cell;
    node = nodes_[node].parent;
  }
}

void LatticeDecoder::FillFeatures(const DecodeRequest& req, const Hyp& h, int t, StepFeatures* f) const {
  f->cell = h.cell;
  f->goal = req.waypoints[h.wp];
  f->phase = req.phases[h.wp];
  f->task = req.task;
  f->final = h.wp == static_cast<int>(req.waypoints.size()) - 1;
  f->prev_move = h.prev;
  f->t = t;
}

Status LatticeDecoder::RunStep(const DecodeRequest& req, const std::vector<Hyp>& rows, int t,
                               bool as_tokens, DecodeResult* result) {
  for (std::size_t i = 0; i < rows.size(); ++i) {
    FillFeatures(req, rows[i], as_tokens ? t + static_cast<int>(i) : t, &feeds_[i]);
  }
  const int n = static_cast<int>(rows.size());
  const auto t0 = Clock::now();
  Status s = as_tokens ? policy_->StepTokens(feeds_.data(), 1, n, logits_.data(), RemainingOut())
                       : policy_->Step(feeds_.data(), n, logits_.data(), RemainingOut());
  const double ms = MsSince(t0);
  result->policy_ms += ms;
  if (config_.record_step_times) result->step_ms.push_back(ms);
  ++result->steps;
  return s;
}

Status LatticeDecoder::Decode(const DecodeRequest& req, DecodeResult* result) {
  if (policy_ == nullptr) return FailedPrecondition("decoder has no policy");
  if (result == nullptr) return InvalidArgument("null decode result");
  if (beam_ < 1) return InvalidArgument("beam width must be >= 1, got " + std::to_string(beam_));
  if (t_max_ < 1) return InvalidArgument("t_max must be >= 1, got " + std::to_string(t_max_));
  if (beam_ > policy_->max_batch()) {
    return FailedPrecondition("beam " + std::to_string(beam_) + " exceeds the policy's max_batch " +
                              std::to_string(policy_->max_batch()));
  }
  if (t_max_ > policy_->max_steps()) {
    return FailedPrecondition("t_max " + std::to_string(t_max_) +
                              " exceeds the policy's reserved steps " +
                              std::to_string(policy_->max_steps()));
  }
  if (!config_.use_mask && config_.mode == Mode::kBeam) {
    return InvalidArgument("the unmasked ablation is greedy-only");
  }
  if (!(value_weight_ >= 0.0)) {
    return InvalidArgument("value_weight must be >= 0, got " + std::to_string(value_weight_));
  }
  if (!(turn_penalty_ >= 0.0) || !std::isfinite(turn_penalty_)) {
    return InvalidArgument("turn_penalty must be a finite number >= 0, got " +
                           std::to_string(turn_penalty_));
  }
  if (merge_ && select_ != BeamSelect::kShortest) {
    return InvalidArgument("merge needs select = shortest (it applies that rule to hypotheses that "
                           "reach the same state)");
  }
  if (dominance_ && !merge_) {
    return InvalidArgument("dominance needs merge (it extends merge to candidates arriving by other "
                           "moves)");
  }
  if (leg_stop_ && select_ != BeamSelect::kShortest) {
    return InvalidArgument("leg_stop needs select = shortest (it applies that rule to each leg)");
  }
  if (closed_ && !leg_stop_) {
    return InvalidArgument("closed needs leg_stop (every hypothesis on a leg must have started it "
                           "at the same step)");
  }
  if (rollout_ && !(value_weight_ > 0.0)) {
    return InvalidArgument("rollout needs value_weight > 0 (it replaces the value the beam ranks by)");
  }
  if (rollout_ && policy_->info().decode.rollout_slack_factor == 0 && policy_->info().decode.rollout_slack_moves == 0) {
    return FailedPrecondition("rollout needs the model's exported rollout_slack (a graph exported with the "
                              "rollout beam)");
  }
  if (leg_best_ && !(rollout_ && leg_stop_)) {
    return InvalidArgument("leg_best needs rollout (its completions) and leg_stop (a leg's finish)");
  }
  if (rollout_width_ < 1 || rollout_width_ > kNumMoves) {
    return InvalidArgument("rollout_width must be in [1, 6], got " + std::to_string(rollout_width_));
  }
  if (!(rollout_tau_ >= 0.0) || !std::isfinite(rollout_tau_)) {
    return InvalidArgument("rollout_tau must be a finite number >= 0, got " + std::to_string(rollout_tau_));
  }
  if (value_weight_ > 0.0 && !policy_->info().has_remaining) {
    return FailedPrecondition("value_weight > 0 needs a model graph with the `remaining` output "
                              "(this one predates it): set value_weight = 0");
  }
  Status s = CheckDecodeRequest(req, lattice_);
  if (!s.ok()) return s;
  SetValueTails(req);
  const auto t0 = Clock::now();
  result->path.clear();
  result->terminated = false;
  result->steps = 0;
  result->rollout_calls = 0;
  result->leg_restarts = 0;
  result->policy_ms = 0.0;
  result->step_ms.clear();
  if (config_.record_step_times) result->step_ms.reserve(t_max_);
  s = policy_->BeginEpisode(req.free->data(), req.free->size());
  if (s.ok()) {
    if (config_.mode == Mode::kBeam) {
      s = beam_draft_max_ > 0 && !rollout_ ? BeamSpeculative(req, result) : Beam(req, result);
    } else {
      s = draft_max_ > 0 ? GreedySpeculative(req, result) : Greedy(req, result);
    }
  }
  result->wall_ms = MsSince(t0);
  return s;
}

Status LatticeDecoder::Greedy(const DecodeRequest& req, DecodeResult* result) {
  live_.assign(1, Hyp{req.start, AdvanceGoal(req.start, 0, req.waypoints), kNumMoves, 0.0, -1, 0});
  Hyp& h = live_[0];
  result->path.reserve(t_max_);
  bool legal[kNumLogits];
  for (int t = 0; t < t_max_; ++t) {
    Status s = RunStep(req, live_, t, /*as_tokens=*/false, result);
    if (!s.ok()) return s;
    if (config_.use_mask) {
      Legal(req, h, legal);
    } else {
      std::fill(legal, legal + kNumLogits, true);
    }
    const int a = MaskedArgmax(logits_.data(), legal);
    if (a == kTerminal) {
      result->terminated = true;
      return Status::Ok();
    }
    const Cell cell = Neighbour(h.cell, a);
    result->path.push_back(cell);
    if (!lattice_.in_bounds(cell)) return Status::Ok();  // only reachable without the mask
    h.cell = cell;
    h.prev = a;
    h.wp = AdvanceGoal(cell, h.wp, req.waypoints);
  }
  return Status::Ok();
}

void LatticeDecoder::DraftStraight(const DecodeRequest& req, int t, int max_moves,
                                   std::vector<Hyp>* draft) const {
  // Repeat the previous move while the next cell is legal and the move still closes the gap to
  // the current sub-goal along its axis. Token j is the state after j drafted moves.
  const Hyp h = (*draft)[0];
  if (h.prev >= kNumMoves) return;
  const int m = h.prev;
  Hyp d = h;
  for (int j = 1; j <= max_moves && t + j < t_max_; ++j) {
    const Cell& goal = req.waypoints[d.wp];
    int axis = 0;
    while (kMoves[m][axis] == 0) ++axis;
    if ((goal[axis] - d.cell[axis]) * kMoves[m][axis] <= 0) break;
    const Cell v = Neighbour(d.cell, m);
    if (!lattice_.in_bounds(v) || (*req.free)[lattice_.flat(v)] == 0) break;
    d.cell = v;
    d.wp = AdvanceGoal(v, d.wp, req.waypoints);
    draft->push_back(d);
  }
}

void LatticeDecoder::DraftManhattan(const DecodeRequest& req, int t, int max_moves,
                                    std::vector<Hyp>* draft) const {
  Hyp d = (*draft)[0];
  for (int j = 1; j <= max_moves && t + j < t_max_; ++j) {
    const Cell& goal = req.waypoints[d.wp];
    if (d.cell == goal) break;  // the next token decides: TERMINAL, or the next sub-goal's turn
    auto closes = [&](int m) {
      int axis = 0;
      while (kMoves[m][axis] == 0) ++axis;
      if ((goal[axis] - d.cell[axis]) * kMoves[m][axis] <= 0) return false;
      const Cell v = Neighbour(d.cell, m);
      return lattice_.in_bounds(v) && (*req.free)[lattice_.flat(v)] != 0;
    };
    int m = d.prev < kNumMoves && closes(d.prev) ? d.prev : -1;
    for (int c = 0; m < 0 && c < kNumMoves; ++c) {
      if (closes(c)) m = c;
    }
    if (m < 0) break;  // every closing move is blocked: the model plans the detour
    d.cell = Neighbour(d.cell, m);
    d.prev = m;
    d.wp = AdvanceGoal(d.cell, d.wp, req.waypoints);
    draft->push_back(d);
  }
}

Status LatticeDecoder::GreedySpeculative(const DecodeRequest& req, DecodeResult* result) {
  Hyp h{req.start, AdvanceGoal(req.start, 0, req.waypoints), kNumMoves, 0.0, -1, 0};
  result->path.reserve(t_max_);
  bool legal[kNumLogits];
  int t = 0;
  while (t < t_max_) {
    draft_.clear();
    draft_.push_back(h);
    if (config_.draft_source == Config::DraftSource::kManhattan) {
      DraftManhattan(req, t, draft_max_, &draft_);
    } else {
      DraftStraight(req, t, draft_max_, &draft_);
    }
    const int n = static_cast<int>(draft_.size());
    const int cache_before = policy_->cache_len();
    Status s = RunStep(req, draft_, t, /*as_tokens=*/true, result);
    if (!s.ok()) return s;
    const int prefix = cache_before == 0 ? policy_->cache_len() - n : 0;
    // Verify: keep drafted move j+1 while the masked argmax of state j equals it; the first
    // disagreement (or the last token) yields the true move of that state.
    int j = 0;
    for (;; ++j) {
      Legal(req, draft_[j], legal);
      const int a = MaskedArgmax(logits_.data() + j * kNumLogits, legal);
      if (j + 1 < n && a == draft_[j + 1].prev) {
        result->path.push_back(draft_[j + 1].cell);
        continue;
      }
      if (a == kTerminal) {
        result->terminated = true;
        return Status::Ok();
      }
      h = draft_[j];
      h.cell = Neighbour(h.cell, a);
      h.prev = a;
      h.wp = AdvanceGoal(h.cell, h.wp, req.waypoints);
      result->path.push_back(h.cell);
      break;
    }
    t += j + 1;
    // Tokens 0..j were fed with their true states; the rest were speculative.
    s = policy_->TruncateCache(cache_before + prefix + j + 1);
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

void LatticeDecoder::ResetReached(const Cell& start, int wp, int step) {
  if (!closed_) return;
  if (++decode_id_ == 0) {  // wrapped: no entry may look current
    std::fill(reached_.begin(), reached_.end(), Reached{});
    decode_id_ = 1;
  }
  ReachedBefore(start, wp, step);
}

bool LatticeDecoder::ReachedBefore(const Cell& cell, int wp, int step) {
  Reached& r = reached_[static_cast<std::size_t>(lattice_.flat(cell))];
  if (r.decode != decode_id_ || r.wp != wp) {
    r = {decode_id_, wp, step};
    return false;
  }
  return r.step < step;
}

int LatticeDecoder::BeamExpand(const DecodeRequest& req, const int* logit_row) {
  constexpr double kNegInf = -std::numeric_limits<double>::infinity();
  bool legal[kNumLogits];
  double z[kNumLogits];
  cand_.clear();
  for (std::size_t i = 0; i < live_.size(); ++i) {
    const Hyp& h = live_[i];
    const float* row = logits_.data() + static_cast<std::size_t>(logit_row[i]) * kNumLogits;
    // A*-style rank: every live hypothesis has the same length, so the model's own estimate of
    // the steps left separates them (pathformer.decode.beam_search: same operations, same order).
    // A "subgoal" head counts the steps to h.wp; value_tail_[h.wp] adds the later legs.
    const double hv = value_weight_ > 0.0
        ? value_weight_ * std::max(static_cast<double>(remaining_[logit_row[i]]) + value_tail_[h.wp], 1.0)
        : 0.0;
    Legal(req, h, legal);
    double m = kNegInf;
    for (int a = 0; a < kNumLogits; ++a) {
      z[a] = legal[a] ? static_cast<double>(row[a]) : kNegInf;
      m = std::max(m, z[a]);
    }
    // Same evaluation order as numpy: sequential sum of exp(z - max) over all 7 entries.
    double sum = 0.0;
    for (int a = 0; a < kNumLogits; ++a) sum += std::exp(z[a] - m);
    const double lse = m + std::log(sum);
    for (int a = 0; a < kNumLogits; ++a) {
      if (legal[a]) {
        // decode.py: turn[a] is turn_penalty * 1.0 for a move other than h.prev after a move of
        // the same leg, else 0.
        const double turn = !h.fresh && h.prev < kNumMoves && a < kNumMoves && a != h.prev ? turn_penalty_ : 0.0;
        const double lp = h.logp + z[a] - lse - turn;
        cand_.push_back({lp - hv, static_cast<int>(i), a, lp});
      }
    }
  }
  if (cand_.empty()) return kEndKeep;
  std::sort(cand_.begin(), cand_.end(), [](const Candidate& x, const Candidate& y) {
    if (x.score != y.score) return x.score > y.score;
    if (x.beam != y.beam) return x.beam < y.beam;
    return x.action < y.action;
  });
  next_live_.clear();
  parents_.clear();
  int top = -1;  // leg_stop: the furthest sub-goal any candidate reaches
  if (leg_stop_) {
    for (const Candidate& c : cand_) {
      if (c.action == kTerminal) continue;
      const Hyp& h = live_[c.beam];
      top = std::max(top, AdvanceGoal(Neighbour(h.cell, c.action), h.wp, req.waypoints));
    }
  }
  closed_cand_.clear();  // closed candidates, in key order: the step's fallback
  for (int pass = 0; pass < 2; ++pass) {
    const bool fallback = pass == 1;
    if (fallback && (!next_live_.empty() || !finished_.empty() || closed_cand_.empty())) break;
    if (fallback && config_.stop_at_dead_end) return kEndKeep;  // live_ stays: no cycle in it
    const std::vector<Candidate>& todo = fallback ? closed_cand_ : cand_;
    for (const Candidate& c : todo) {
      const Hyp& h = live_[c.beam];
      if (c.action == kTerminal) {
        Hyp f = h;
        f.logp = c.logp;
        finished_.push_back({FinalScore(req, f), f});
        continue;
      }
      const Cell cell = Neighbour(h.cell, c.action);
      const int wp = AdvanceGoal(cell, h.wp, req.waypoints);
      if (wp < top) continue;  // a leg's laggard: longer than a candidate that finished that leg
      if (closed_ && !fallback && ReachedBefore(cell, wp, h.len + 1)) {
        closed_cand_.push_back(c);  // reached earlier on this leg: a longer leg
        continue;
      }
      const int turns = h.turns + (!h.fresh && h.prev < kNumMoves && c.action != h.prev ? 1 : 0);
      if (dominance_) {  // merge extended: same cell and sub-goal, any arriving move
        const bool fresh = wp != h.wp;
        CollectMoves(h.node, h.len, &moves_c_);
        moves_c_.push_back(c.action);  // within the t_max reserved: h.len < t_max
        bool dominated = false;
        for (std::size_t k = 0; k < next_live_.size() && !dominated; ++k) {
          const Hyp& o = next_live_[k];
          if (!(o.cell == cell && o.wp == wp)) continue;
          CollectMoves(o.node, o.len, &moves_b_);
          dominated = Dominates(o.turns, moves_b_, o.fresh, o.prev == c.action, turns, moves_c_, fresh);
        }
        if (dominated) continue;
        // The first entry it beats takes its path (and keeps its key and cache slot); the others
        // it beats are dropped, order kept.
        int first = -1;
        std::size_t kept = 0;
        for (std::size_t k = 0; k < next_live_.size(); ++k) {
          Hyp& o = next_live_[k];
          bool beaten = false;
          if (o.cell == cell && o.wp == wp) {
            CollectMoves(o.node, o.len, &moves_b_);
            beaten = Dominates(turns, moves_c_, fresh, o.prev == c.action, o.turns, moves_b_, o.fresh);
          }
          if (beaten && first >= 0) continue;
          if (beaten) {
            first = static_cast<int>(kept);
            nodes_[o.node] = {cell, h.node, c.action};  // o's node was made in this step: reuse it
            o.prev = c.action;
            o.turns = turns;
            o.fresh = fresh;
            InheritRollout(h, c.action, wp, &o);
            parents_[k] = c.beam;
          }
          next_live_[kept] = o;
          parents_[kept] = parents_[k];
          ++kept;
        }
        next_live_.resize(kept);
        parents_.resize(kept);
        if (first >= 0) continue;
      } else if (merge_) {
        std::size_t dup = 0;
        while (dup < next_live_.size() && !(next_live_[dup].cell == cell && next_live_[dup].prev == c.action &&
                                              next_live_[dup].wp == wp)) {
          ++dup;
        }
        if (dup < next_live_.size()) {  // same state, lower key: keep the key, take a dominant path
          Hyp& o = next_live_[dup];
          if (turns < o.turns || (turns == o.turns && ExtendedMovesBefore(h, c.action, o))) {
            nodes_[o.node] = {cell, h.node, c.action};  // o's node was made in this step: reuse it
            o.turns = turns;
            o.fresh = wp != h.wp;
            InheritRollout(h, c.action, wp, &o);
            parents_[dup] = c.beam;
          }
          continue;
        }
      }
      if (static_cast<int>(next_live_.size()) < beam_) {
        nodes_.push_back({cell, h.node, c.action});
        next_live_.push_back({cell, wp, c.action, c.logp, static_cast<int>(nodes_.size()) - 1, h.len + 1,
                              c.score, turns, wp != h.wp});
        InheritRollout(h, c.action, wp, &next_live_.back());
        parents_.push_back(c.beam);
      }
      if (static_cast<int>(next_live_.size()) >= beam_ &&
          static_cast<int>(finished_.size()) >= beam_) {
        break;
      }
    }
  }
  if (beam_prune_ > 0.0 && !next_live_.empty()) {
    // next_live_ is in key order: its first entry is the best live hypothesis.
    const double floor = next_live_[0].key - beam_prune_;
    std::size_t k = 0;
    for (std::size_t i = 0; i < next_live_.size(); ++i) {
      if (next_live_[i].key >= floor) {
        next_live_[k] = next_live_[i];
        parents_[k] = parents_[i];
        ++k;
      }
    }
    next_live_.resize(k);
    parents_.resize(k);
  }
  // Every later finish would be longer than the ones of this step.
  if (select_ == BeamSelect::kShortest && !finished_.empty()) return kEnd;
  if (static_cast<int>(finished_.size()) >= beam_ || next_live_.empty()) return kEnd;
  // Stop once no live hypothesis can beat the best finished one (log-probs only decrease, and
  // a live hypothesis of length L finishes with length >= L).
  if (!finished_.empty() && alpha_ == 0.0) {
    double best_f = kNegInf;
    for (const Finished& f : finished_) best_f = std::max(best_f, f.score);
    double best_live = kNegInf;
    for (const Hyp& h : next_live_) best_live = std::max(best_live, h.logp);
    if (best_live - value_weight_ * next_live_[0].len <= best_f) return kEnd;
  }
  return kContinue;
}

Status LatticeDecoder::Beam(const DecodeRequest& req, DecodeResult* result) {
  nodes_.clear();
  finished_.clear();
  live_.assign(1, Hyp{req.start, AdvanceGoal(req.start, 0, req.waypoints), kNumMoves, 0.0, -1, 0});
  ResetReached(live_[0].cell, live_[0].wp);
  for (int i = 0; i < beam_; ++i) logit_row_[i] = i;
  ro_moves_.clear();
  ro_span_.clear();
  lb_valid_ = false;
  for (int t = 0; t < t_max_; ++t) {
    Status s = RunStep(req, live_, t, /*as_tokens=*/false, result);
    if (!s.ok()) return s;
    if (rollout_) {
      s = RolloutValues(req, t, result);
      if (!s.ok()) return s;
    }
    const int e = BeamExpand(req, logit_row_.data());
    if (e == kEndKeep) break;
    if (leg_best_) {
      int outcome = kLegNone;
      s = LegBest(req, &t, result, &outcome);
      if (!s.ok()) return s;
      if (outcome == kLegAnswer) return Status::Ok();
      if (outcome == kLegRestart) continue;
    }
    if (e == kEnd) {
      live_.swap(next_live_);
      break;
    }
    if (t + 1 < t_max_) {  // the cache is not read after the last step
      s = policy_->ReorderCache(parents_.data(), static_cast<int>(parents_.size()));
      if (!s.ok()) return s;
    }
    live_.swap(next_live_);
  }
  SelectBest(req, result);
  return Status::Ok();
}

void LatticeDecoder::InheritRollout(const Hyp& h, int move, int wp, Hyp* child) const {
  child->ro = kRolloutUnknown;
  child->ro_pos = 0;
  if (h.ro < 0 || wp != h.wp) return;
  const int at = ro_span_[h.ro][0] + h.ro_pos;
  if (ro_span_[h.ro][1] - at > 1 && ro_moves_[at] == move) {
    child->ro = h.ro;
    child->ro_pos = h.ro_pos + 1;
  }
}

double LatticeDecoder::MovesCost(int prev, const int* moves, int n) const {
  // pathformer.decode._rollout_cost: the same sum in the same order.
  double cost = 0.0;
  for (int k = 0; k < n; ++k) {
    cost += 1.0 + (prev != kNumMoves && moves[k] != prev ? rollout_turn_cost_ : 0.0);
    prev = moves[k];
  }
  return cost;
}

double LatticeDecoder::RolloutCost(const Hyp& h) const {
  const int begin = ro_span_[h.ro][0] + h.ro_pos;
  return MovesCost(h.fresh ? kNumMoves : h.prev, ro_moves_.data() + begin, ro_span_[h.ro][1] - begin);
}

void LatticeDecoder::OfferCompletion(const Hyp& h, const std::vector<int>& future) {
  // pathformer.decode._path_key: (length, turns within legs, moves); a rollout stays on h's leg.
  const int len = h.len + static_cast<int>(future.size());
  int turns = h.turns;
  int prev = h.fresh ? kNumMoves : h.prev;
  for (int m : future) {
    turns += prev != kNumMoves && m != prev ? 1 : 0;
    prev = m;
  }
  bool have_moves = false;
  if (lb_valid_) {
    if (len != lb_len_) {
      if (len > lb_len_) return;
    } else if (turns != lb_turns_) {
      if (turns > lb_turns_) return;
    } else {
      CollectMoves(h.node, h.len, &lb_try_);
      lb_try_.insert(lb_try_.end(), future.begin(), future.end());
      if (!std::lexicographical_compare(lb_try_.begin(), lb_try_.end(), lb_moves_.begin(), lb_moves_.end())) {
        return;
      }
      have_moves = true;
    }
  }
  if (!have_moves) {
    CollectMoves(h.node, h.len, &lb_try_);
    lb_try_.insert(lb_try_.end(), future.begin(), future.end());
  }
  lb_moves_.swap(lb_try_);
  lb_future_.assign(future.begin(), future.end());
  lb_valid_ = true;
  lb_node_ = h.node;
  lb_prefix_len_ = h.len;
  lb_len_ = len;
  lb_turns_ = turns;
}

bool LatticeDecoder::CompletionBefore(const Hyp& h) {
  if (lb_len_ != h.len) return lb_len_ < h.len;
  if (lb_turns_ != h.turns) return lb_turns_ < h.turns;
  CollectMoves(h.node, h.len, &moves_b_);
  return std::lexicographical_compare(lb_moves_.begin(), lb_moves_.end(), moves_b_.begin(), moves_b_.end());
}

Status LatticeDecoder::LegBest(const DecodeRequest& req, int* t, DecodeResult* result, int* outcome) {
  // pathformer.decode.beam_search (leg_best): once a leg has finishers (TERMINAL on the final
  // leg, else the next live set's hypotheses past the live set's sub-goal), the kept completion
  // wins only if it comes before every one of them; either way the leg's record ends there.
  *outcome = kLegNone;
  if (!lb_valid_) return Status::Ok();
  int cur = -1;
  for (const Hyp& h : live_) cur = std::max(cur, h.wp);
  bool any = false;
  bool beats = true;
  for (const Finished& f : finished_) {
    any = true;
    beats = beats && CompletionBefore(f.hyp);
  }
  for (const Hyp& h : next_live_) {
    if (h.wp <= cur) continue;
    any = true;
    beats = beats && CompletionBefore(h);
  }
  if (!any) return Status::Ok();
  lb_valid_ = false;
  if (!beats) return Status::Ok();
  Cell cell = lb_prefix_len_ > 0 ? nodes_[lb_node_].cell : req.start;
  if (!finished_.empty()) {  // the final leg: the completion is the answer
    ExtractPath(lb_node_, lb_prefix_len_, &result->path);
    for (int m : lb_future_) {
      cell = Neighbour(cell, m);
      result->path.push_back(cell);
    }
    result->terminated = true;
    *outcome = kLegAnswer;
    return Status::Ok();
  }
  int node = lb_node_;
  for (int m : lb_future_) {
    cell = Neighbour(cell, m);
    nodes_.push_back({cell, node, m});
    node = static_cast<int>(nodes_.size()) - 1;
  }
  Hyp h{cell, AdvanceGoal(cell, cur, req.waypoints), lb_future_.back(), 0.0, node, lb_len_};
  h.turns = lb_turns_;
  h.fresh = true;  // the completion ends on the leg's waypoint
  h.ro = kRolloutUnknown;
  // The states before each of its moves, tokens 0..len-1 of one row from an empty cache, in
  // calls of up to max_tokens_per_step tokens (Python feeds them in one call: float rounding).
  Status s = policy_->BeginEpisode(req.free->data(), req.free->size());
  if (!s.ok()) return s;
  Hyp st{req.start, AdvanceGoal(req.start, 0, req.waypoints), kNumMoves, 0.0, -1, 0};
  const int chunk = static_cast<int>(lb_feeds_.size());
  int k = 0;
  for (int j = 0; j < lb_len_; ++j) {
    FillFeatures(req, st, j, &lb_feeds_[k++]);
    if (k == chunk || j + 1 == lb_len_) {
      const auto t0 = Clock::now();
      s = policy_->StepTokens(lb_feeds_.data(), 1, k, lb_logits_.data(), nullptr);
      result->policy_ms += MsSince(t0);
      ++result->steps;
      if (!s.ok()) return s;
      k = 0;
    }
    const int m = lb_moves_[j];
    st.cell = Neighbour(st.cell, m);
    st.prev = m;
    st.wp = AdvanceGoal(st.cell, st.wp, req.waypoints);
  }
  live_.assign(1, h);
  ResetReached(h.cell, h.wp, lb_len_);
  *t = lb_len_ - 1;
  ++result->leg_restarts;
  *outcome = kLegRestart;
  return Status::Ok();
}

Status LatticeDecoder::RolloutValues(const DecodeRequest& req, int t, DecodeResult* result) {
  // pathformer.decode.beam_search / _rollouts: states at their (final) goal cost 0; states with
  // a rollout read it; the rest roll out together, rollout_width passes (pass r starts with the
  // r-th best legal move), each later move the masked argmax of its own row; the cheapest wins.
  ro_rows_.clear();
  for (std::size_t i = 0; i < live_.size(); ++i) {
    Hyp& h = live_[i];
    if (h.cell == req.waypoints[h.wp]) {
      remaining_[i] = 0.0f;
    } else if (h.ro >= 0) {
      remaining_[i] = static_cast<float>(RolloutCost(h));
    } else {
      ro_rows_.push_back(static_cast<int>(i));
    }
  }
  if (ro_rows_.empty()) return Status::Ok();
  const int n = static_cast<int>(ro_rows_.size());
  for (int j = 0; j < n; ++j) {
    ro_best_cost_[j] = std::numeric_limits<double>::infinity();
    ro_best_[j].clear();
  }
  Status s = policy_->SaveCache(&ro_snapshot_);
  if (!s.ok()) return s;
  constexpr double kNegInf = -std::numeric_limits<double>::infinity();
  bool legal[kNumLogits];
  double z[kNumLogits];
  for (int rank = 0; rank < rollout_width_; ++rank) {
    if (rank > 0) {
      s = policy_->RestoreCache(ro_snapshot_);
      if (!s.ok()) return s;
    }
    s = policy_->ReorderCache(ro_rows_.data(), n);
    if (!s.ok()) return s;
    for (int j = 0; j < n; ++j) {
      const Hyp& h = live_[ro_rows_[j]];
      const Cell& g = req.waypoints[h.wp];
      const int l1 = std::abs(h.cell[0] - g[0]) + std::abs(h.cell[1] - g[1]) + std::abs(h.cell[2] - g[2]);
      ro_limit_[j] = std::min(policy_->info().decode.rollout_slack_factor * l1 +
                                  policy_->info().decode.rollout_slack_moves, t_max_ - t - 1);
      ro_head_[j] = h.fresh ? kNumMoves : h.prev;
      ro_cell_[j] = h.cell;
      ro_future_[j].clear();
      ro_failed_[j] = false;
    }
    // Row a of the current call is rollout ro_active_[a]; the first moves read the beam's rows.
    ro_active_.resize(n);
    for (int j = 0; j < n; ++j) ro_active_[j] = j;
    const float* lo = nullptr;
    int tt = t + 1;
    bool first = true;
    while (!ro_active_.empty()) {
      ro_next_.clear();
      ro_keep_.clear();
      for (std::size_t a = 0; a < ro_active_.size(); ++a) {
        const int j = ro_active_[a];
        const float* row = first ? logits_.data() + static_cast<std::size_t>(ro_rows_[j]) * kNumLogits
                                 : lo + a * kNumLogits;
        MoveMask(req, ro_cell_[j], legal);  // a rollout never ends by TERMINAL
        int n_legal = 0;
        for (int m = 0; m < kNumLogits; ++m) {
          n_legal += legal[m] ? 1 : 0;
          // decode._rollout_pass: logits - tau * turning(heading), -inf where illegal
          const double turn = ro_head_[j] < kNumMoves && m < kNumMoves && m != ro_head_[j] ? rollout_tau_ : 0.0;
          z[m] = legal[m] ? static_cast<double>(row[m]) - turn : kNegInf;
        }
        if (n_legal == 0 || static_cast<int>(ro_future_[j].size()) >= ro_limit_[j] ||
            (first && rank >= n_legal)) {
          ro_failed_[j] = true;
          continue;
        }
        // The (first ? rank : 0)-th best: the maximum, ties to the lower move (np.argmax, and
        // np.argsort(-z, stable) for the first move of a pass r > 0), after dropping the better ones.
        int best_m = 0;
        for (int pick = 0; pick <= (first ? rank : 0); ++pick) {
          double best = kNegInf;
          best_m = -1;
          for (int m = 0; m < kNumLogits; ++m) {
            if (z[m] > best) {
              best = z[m];
              best_m = m;
            }
          }
          if (pick < (first ? rank : 0)) z[best_m] = kNegInf;
        }
        ro_cell_[j] = Neighbour(ro_cell_[j], best_m);
        ro_head_[j] = best_m;
        ro_future_[j].push_back(best_m);
        if (ro_cell_[j] != req.waypoints[live_[ro_rows_[j]].wp]) {
          ro_next_.push_back(j);
          ro_keep_.push_back(static_cast<int>(a));
        }
      }
      if (ro_next_.empty()) break;
      if (ro_keep_.size() != ro_active_.size()) {  // cache row a is rollout ro_active_[a]
        s = policy_->ReorderCache(ro_keep_.data(), static_cast<int>(ro_keep_.size()));
        if (!s.ok()) return s;
      }
      const int b = static_cast<int>(ro_next_.size());
      for (int a = 0; a < b; ++a) {
        const int j = ro_next_[a];
        Hyp st = live_[ro_rows_[j]];
        st.cell = ro_cell_[j];
        st.prev = ro_head_[j];
        FillFeatures(req, st, tt, &ro_feeds_[a]);
      }
      const auto t0 = Clock::now();
      s = policy_->Step(ro_feeds_.data(), b, ro_logits_.data(), nullptr);
      result->policy_ms += MsSince(t0);
      ++result->steps;
      ++result->rollout_calls;
      if (!s.ok()) return s;
      lo = ro_logits_.data();
      ro_active_.swap(ro_next_);
      first = false;
      ++tt;
    }
    for (int j = 0; j < n; ++j) {  // the cheapest pass so far (the first of equal costs)
      if (ro_failed_[j]) continue;
      const Hyp& h = live_[ro_rows_[j]];
      if (leg_best_) OfferCompletion(h, ro_future_[j]);
      const double c = MovesCost(h.fresh ? kNumMoves : h.prev, ro_future_[j].data(),
                                 static_cast<int>(ro_future_[j].size()));
      if (c < ro_best_cost_[j]) {
        ro_best_cost_[j] = c;
        ro_best_[j].swap(ro_future_[j]);
      }
    }
  }
  s = policy_->RestoreCache(ro_snapshot_);
  if (!s.ok()) return s;
  for (int j = 0; j < n; ++j) {
    Hyp& h = live_[ro_rows_[j]];
    if (!std::isfinite(ro_best_cost_[j])) {
      h.ro = kRolloutFailed;  // the head's remaining_ stays
      continue;
    }
    h.ro = static_cast<int>(ro_span_.size());
    h.ro_pos = 0;
    ro_span_.push_back({static_cast<int>(ro_moves_.size()),
                        static_cast<int>(ro_moves_.size() + ro_best_[j].size())});
    ro_moves_.insert(ro_moves_.end(), ro_best_[j].begin(), ro_best_[j].end());
    remaining_[ro_rows_[j]] = static_cast<float>(ro_best_cost_[j]);
  }
  return Status::Ok();
}

Status LatticeDecoder::BeamSpeculative(const DecodeRequest& req, DecodeResult* result) {
  nodes_.clear();
  finished_.clear();
  live_.assign(1, Hyp{req.start, AdvanceGoal(req.start, 0, req.waypoints), kNumMoves, 0.0, -1, 0});
  ResetReached(live_[0].cell, live_[0].wp);
  const int stride = beam_draft_max_ + 1;
  int draft = beam_draft_max_;  // moves drafted per row this call (Config::beam_adaptive_draft)
  int t = 0;
  while (t < t_max_) {
    // Row i: the state of live_[i], then its drafted moves; all rows padded to n tokens with
    // their last state (causal attention keeps padding out of the real tokens' logits).
    const int rows = static_cast<int>(live_.size());
    int n = 1;
    for (int i = 0; i < rows; ++i) {
      draft_.clear();
      draft_.push_back(live_[i]);
      DraftManhattan(req, t, draft, &draft_);
      row_len_[i] = static_cast<int>(draft_.size());
      std::copy(draft_.begin(), draft_.end(), row_tokens_.begin() + i * stride);
      n = std::max(n, row_len_[i]);
    }
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < n; ++j) {
        FillFeatures(req, row_tokens_[i * stride + std::min(j, row_len_[i] - 1)], t + j, &feeds_[i * n + j]);
      }
    }
    const int cache_before = policy_->cache_len();
    const auto t0 = Clock::now();
    Status s = policy_->StepTokens(feeds_.data(), rows, n, logits_.data(), RemainingOut());
    const double ms = MsSince(t0);
    result->policy_ms += ms;
    if (config_.record_step_times) result->step_ms.push_back(ms);
    ++result->steps;
    if (!s.ok()) return s;
    const int prefix = cache_before == 0 ? policy_->cache_len() - n : 0;
    for (int i = 0; i < rows; ++i) cur_row_[i] = i;
    // Advance the beam through the computed logits: hypothesis i sits at depth d of row
    // cur_row_[i] (its state is that row's token d).
    for (int d = 0;; ++d) {
      for (std::size_t i = 0; i < live_.size(); ++i) logit_row_[i] = cur_row_[i] * n + d;
      const int e = BeamExpand(req, logit_row_.data());
      if (e == kEndKeep) {
        SelectBest(req, result);
        return Status::Ok();
      }
      if (e == kEnd || ++t >= t_max_) {
        live_.swap(next_live_);
        SelectBest(req, result);
        return Status::Ok();
      }
      bool covered = true;
      for (std::size_t k = 0; k < next_live_.size() && covered; ++k) {
        const int r = cur_row_[parents_[k]];
        covered = d + 1 < row_len_[r] && row_tokens_[r * stride + d + 1].prev == next_live_[k].prev;
      }
      if (covered) {  // every child's state was fed as its row's next token
        for (std::size_t k = 0; k < next_live_.size(); ++k) next_row_[k] = cur_row_[parents_[k]];
        std::copy(next_row_.begin(), next_row_.begin() + next_live_.size(), cur_row_.begin());
        live_.swap(next_live_);
        continue;
      }
      if (config_.beam_adaptive_draft) draft = std::clamp(2 * (d + 1), 1, beam_draft_max_);
      // Tokens 0..d of every row were true states; keep them, then the parents' rows.
      s = policy_->TruncateCache(cache_before + prefix + d + 1);
      if (!s.ok()) return s;
      for (std::size_t k = 0; k < next_live_.size(); ++k) row_parents_[k] = cur_row_[parents_[k]];
      s = policy_->ReorderCache(row_parents_.data(), static_cast<int>(next_live_.size()));
      if (!s.ok()) return s;
      live_.swap(next_live_);
      break;
    }
  }
  SelectBest(req, result);
  return Status::Ok();
}

void LatticeDecoder::SelectBest(const DecodeRequest& req, DecodeResult* result) {
  // Python's max(): the first of equal maxima wins.
  if (!finished_.empty()) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < finished_.size(); ++i) {
      const Finished& f = finished_[i];
      const Finished& b = finished_[best];
      if (select_ == BeamSelect::kShortest) {
        // decode.py: min over (length, turns, move indices); distinct hypotheses are distinct
        // paths, so the move order settles every remaining tie.
        if (f.hyp.len != b.hyp.len) {
          if (f.hyp.len < b.hyp.len) best = i;
        } else if (f.hyp.turns != b.hyp.turns) {
          if (f.hyp.turns < b.hyp.turns) best = i;
        } else if (MovesBefore(f.hyp, b.hyp)) {
          best = i;
        }
      } else if (f.score > b.score) {
        best = i;
      }
    }
    ExtractPath(finished_[best].hyp.node, finished_[best].hyp.len, &result->path);
    result->terminated = true;
    return;
  }
  if (!live_.empty()) {
    std::size_t best = 0;
    double best_score = FinalScore(req, live_[0]);
    for (std::size_t i = 1; i < live_.size(); ++i) {
      const double sc = FinalScore(req, live_[i]);
      if (sc > best_score) {
        best = i;
        best_score = sc;
      }
    }
    ExtractPath(live_[best].node, live_[best].len, &result->path);
  }
  result->terminated = false;
}

}  // namespace pathformer
