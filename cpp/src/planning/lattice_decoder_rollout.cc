// LatticeDecoder rollout beam: the value of a live hypothesis is the cost of the policy's own
// greedy rollout to its sub-goal (batched, on a copy of the beam's cache), inherited by the child
// that follows it; leg_best takes a leg's best rollout completion when it beats every finisher.
#include "pathformer/planning/lattice_decoder.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <vector>

#include "lattice_decoder_internal.h"

namespace pathformer {
namespace {

using decoder_internal::Clock;
using decoder_internal::MsSince;
using decoder_internal::Neighbour;

}  // namespace

void LatticeDecoder::InheritRollout(const Hyp& h, int move, int wp, Hyp* child) const {
  child->ro = kRolloutUnknown;
  child->ro_pos = 0;
  child->ro_alt = -1;
  child->ro_reuse = -1;
  if (h.ro < 0 || wp != h.wp) return;
  if (h.ro_alt >= 0 && ro_span_[h.ro_alt][1] - ro_span_[h.ro_alt][0] > 1 &&
      ro_moves_[ro_span_[h.ro_alt][0]] == move) {
    child->ro_reuse = h.ro_alt;
  }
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
  h.ro_alt = -1;
  h.ro_reuse = -1;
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
    ro_alt_[j].clear();
    // Drafted: a state whose move began its parent's other pass has that pass's rest as its
    // first pass (the same history, the same argmax), unless the rest runs past its own limit.
    ro_reuse_row_[j] = -1;
    const Hyp& h = live_[ro_rows_[j]];
    if (rollout_draft_max_ > 0 && h.ro_reuse >= 0) {
      const Cell& g = req.waypoints[h.wp];
      const int l1 = std::abs(h.cell[0] - g[0]) + std::abs(h.cell[1] - g[1]) + std::abs(h.cell[2] - g[2]);
      const int limit = std::min(policy_->info().decode.rollout_slack_factor * l1 +
                                     policy_->info().decode.rollout_slack_moves, t_max_ - t - 1);
      const int rest = ro_span_[h.ro_reuse][1] - ro_span_[h.ro_reuse][0] - 1;
      if (rest <= limit) ro_reuse_row_[j] = h.ro_reuse;
    }
  }
  Status s = policy_->SaveCache(&ro_snapshot_);
  if (!s.ok()) return s;
  constexpr double kNegInf = -std::numeric_limits<double>::infinity();
  bool legal[kNumLogits];
  double z[kNumLogits];
  // Drafted: as many passes per group of calls as the policy's rows hold.
  const int group = rollout_draft_max_ > 0 ? std::max(1, policy_->max_batch() / n) : 1;
  for (int rank = 0; rank < rollout_width_; ++rank) {
    if (rollout_draft_max_ > 0) {
      const int r0 = rank - rank % group;
      if (rank == r0) {
        s = RolloutPassesDrafted(req, t, r0, std::min(rollout_width_, r0 + group), result);
        if (!s.ok()) return s;
      }
      for (int j = 0; j < n; ++j) {
        const int q = (rank - r0) * n + j;
        ro_failed_[j] = sro_status_[q] == kRowFailed;
        ro_future_[j].swap(sro_moves_[q]);
      }
    } else {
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
    }
    for (int j = 0; j < n; ++j) {  // the cheapest pass so far (the first of equal costs)
      if (ro_failed_[j]) continue;
      const Hyp& h = live_[ro_rows_[j]];
      if (leg_best_) OfferCompletion(h, ro_future_[j]);
      const double c = MovesCost(h.fresh ? kNumMoves : h.prev, ro_future_[j].data(),
                                 static_cast<int>(ro_future_[j].size()));
      if (c < ro_best_cost_[j]) {
        const bool had = std::isfinite(ro_best_cost_[j]);
        ro_best_cost_[j] = c;
        ro_best_[j].swap(ro_future_[j]);
        if (had && rollout_draft_max_ > 0) ro_alt_[j].swap(ro_future_[j]);  // the former best
      } else if (rollout_draft_max_ > 0) {
        ro_alt_[j].swap(ro_future_[j]);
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
    h.ro_alt = -1;
    if (ro_alt_[j].size() > 1) {
      h.ro_alt = static_cast<int>(ro_span_.size());
      ro_span_.push_back({static_cast<int>(ro_moves_.size()),
                          static_cast<int>(ro_moves_.size() + ro_alt_[j].size())});
      ro_moves_.insert(ro_moves_.end(), ro_alt_[j].begin(), ro_alt_[j].end());
    }
  }
  return Status::Ok();
}

}  // namespace pathformer
