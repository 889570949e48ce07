// LatticeDecoder drafting: moves drafted ahead (straight, or the expert's Manhattan path) and
// verified in one multi-token policy call, for greedy (the longest agreeing prefix is kept) and
// for the beam (it advances through the drafted rows while every child follows its row).
// Every kept move is the model's own masked argmax / beam choice: the paths equal the plain modes'.
#include "pathformer/planning/lattice_decoder.h"

#include <algorithm>
#include <vector>

#include "lattice_decoder_internal.h"

namespace pathformer {
namespace {

using decoder_internal::Clock;
using decoder_internal::MsSince;
using decoder_internal::Neighbour;

}  // namespace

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
    if (req.allowed != nullptr && !req.allowed->Allowed(lattice_.flat(v))) break;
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
      return lattice_.in_bounds(v) && (*req.free)[lattice_.flat(v)] != 0 &&
             (req.allowed == nullptr || req.allowed->Allowed(lattice_.flat(v)));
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
  const int t_end = req.max_steps > 0 ? std::min(t_max_, req.max_steps) : t_max_;
  while (t < t_end) {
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
    const int row_draft = config_.beam_draft_tokens > 0
        ? std::clamp(config_.beam_draft_tokens / rows - 1, 1, draft) : draft;
    int n = 1;
    for (int i = 0; i < rows; ++i) {
      draft_.clear();
      draft_.push_back(live_[i]);
      DraftManhattan(req, t, row_draft, &draft_);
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

}  // namespace pathformer
