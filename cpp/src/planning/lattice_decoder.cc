// LatticeDecoder: the request check, the configuration (the model's exported defaults, the
// workspace reserved once), Decode()'s dispatch, the masks and the step token shared by every
// mode, and plain greedy decoding. Beam search: lattice_decoder_beam.cc; the value rollouts and
// leg_best: lattice_decoder_rollout.cc; drafted (speculative) greedy and beam:
// lattice_decoder_draft.cc.
#include "pathformer/planning/lattice_decoder.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include "lattice_decoder_internal.h"

namespace pathformer {
namespace {

using decoder_internal::Clock;
using decoder_internal::MsSince;
using decoder_internal::Neighbour;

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
    rollout_ = false;
    leg_best_ = false;
  }
  if (closed_) reached_.resize(static_cast<std::size_t>(lattice_.num_cells()));
  const std::size_t b = std::max(beam_, 1);
  const std::size_t t = std::max(t_max_, 1);
  live_.reserve(b);
  next_live_.reserve(b);
  // A step adds at most one node per kept hypothesis (merge reuses the node of the entry it
  // replaces); leg_best: a restart adds the nodes of its rollout's moves, at most t_max_ in a decode.
  nodes_.reserve(b * t + 1 + (leg_best_ ? t : 0));
  cand_.reserve(b * kNumLogits);
  closed_cand_.reserve(b * kNumLogits);
  finished_.reserve(b * t + 1);
  parents_.reserve(b);
  moves_a_.reserve(t);
  moves_b_.reserve(t);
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
    ro_alt_.resize(b);
    for (auto& f : ro_alt_) f.reserve(t);
    ro_reuse_row_.resize(b);
    ro_feeds_.resize(b);
    ro_logits_.resize(b * kNumLogits);
    ro_span_.reserve(b * t);
    ro_moves_.reserve(b * t * 8);
    if (policy_ != nullptr && config.rollout_speculative_draft > 0) {
      const int max_tok = policy_->config().max_tokens_per_step;
      rollout_draft_max_ = std::max(0, std::min(config.rollout_speculative_draft, max_tok - 1));
      const std::size_t q = static_cast<std::size_t>(std::max(policy_->max_batch(), 1));
      rollout_draft_rows_ = std::clamp(config.rollout_draft_rows, 1, static_cast<int>(q));
      for (auto* v : {&sro_moves_, &sro_draft_}) {
        v->resize(q);
        for (auto& m : *v) m.reserve(t + 1);
      }
      sro_cells_.resize(q);
      for (auto& c : sro_cells_) c.reserve(t + 1);
      for (auto* v : {&sro_status_, &sro_limit_, &sro_room_, &sro_ntok_, &sro_true_}) v->resize(q);
      for (auto* v : {&sro_active_, &sro_keep_, &sro_parents_}) v->reserve(q);
      sro_feeds_.resize(q * static_cast<std::size_t>(max_tok));
      sro_logits_.resize(q * static_cast<std::size_t>(max_tok) * kNumLogits);
    }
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
    legal[m] = lattice_.in_bounds(v) && (*req.free)[lattice_.flat(v)] != 0 &&
               (req.allowed == nullptr || req.allowed->Allowed(lattice_.flat(v)));
  }
  legal[kTerminal] = false;
}

void LatticeDecoder::Legal(const DecodeRequest& req, const Hyp& h, bool legal[kNumLogits]) const {
  MoveMask(req, h.cell, legal);
  legal[kTerminal] = AtFinal(req, h);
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
  const int t_end = req.max_steps > 0 ? std::min(t_max_, req.max_steps) : t_max_;
  for (int t = 0; t < t_end; ++t) {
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

}  // namespace pathformer
