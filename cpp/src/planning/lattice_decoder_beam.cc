// LatticeDecoder beam search: one step's expansion (rank key, turn penalty, leg_stop, closed,
// merge, pruning, the stop rules), the beam loop one token per row, the final
// selection (score, or shortest: length, turns, move order) and the move-order comparisons.
#include "pathformer/planning/lattice_decoder.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lattice_decoder_internal.h"

namespace pathformer {
namespace {

using decoder_internal::Neighbour;

}  // namespace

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

void LatticeDecoder::ExtractPath(int node, int len, std::vector<Cell>* path) const {
  path->assign(len, Cell{});
  for (int i = len - 1; i >= 0; --i) {
    (*path)[i] = nodes_[node].cell;
    node = nodes_[node].parent;
  }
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
      if (merge_) {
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
