// LatticeDecoder drafted rollouts (Config::rollout_speculative_draft): the rollout beam's greedy
// rollouts verified many moves per policy call, the passes of every state that needs one as rows
// of the same calls. Each kept move is the rollout's own masked, turn-charged argmax of its state
// (lattice_decoder_rollout.cc, pathformer.decode._rollout_pass), so the rollouts are those of one
// move per call; the draft only decides how many moves one call checks.
#include "pathformer/planning/lattice_decoder.h"

#include <algorithm>
#include <cstdlib>
#include <limits>

#include "lattice_decoder_internal.h"

namespace pathformer {
namespace {

using decoder_internal::Clock;
using decoder_internal::MsSince;
using decoder_internal::Neighbour;

}  // namespace

Status LatticeDecoder::RolloutPassesDrafted(const DecodeRequest& req, int t, int rank_begin, int rank_end,
                                            DecodeResult* result) {
  constexpr double kNegInf = -std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(ro_rows_.size());
  const int rows = (rank_end - rank_begin) * n;  // <= max_batch (RolloutValues' group)
  const int max_tok = policy_->config().max_tokens_per_step;
  Status s;
  bool legal[kNumLogits];
  double z[kNumLogits];
  // The move a rollout takes from (cell, heading) given its logits row: the pick-th best legal
  // move with turns charged rollout_tau (ties to the lower move, as np.argmax / stable argsort);
  // -1 when the state has no pick-th legal move.
  auto choose = [&](const float* row, const Cell& cell, int head, int pick) {
    MoveMask(req, cell, legal);  // a rollout never ends by TERMINAL
    int n_legal = 0;
    for (int m = 0; m < kNumLogits; ++m) {
      n_legal += legal[m] ? 1 : 0;
      const double turn = head < kNumMoves && m < kNumMoves && m != head ? rollout_tau_ : 0.0;
      z[m] = legal[m] ? static_cast<double>(row[m]) - turn : kNegInf;
    }
    if (n_legal <= pick) return -1;
    int best_m = -1;
    for (int p = 0; p <= pick; ++p) {
      double best = kNegInf;
      best_m = -1;
      for (int m = 0; m < kNumLogits; ++m) {
        if (z[m] > best) {
          best = z[m];
          best_m = m;
        }
      }
      if (p < pick) z[best_m] = kNegInf;
    }
    return best_m;
  };
  // First moves, from the beam's own logits of each state.
  sro_active_.clear();
  for (int q = 0; q < rows; ++q) {
    const int j = q % n;
    const Hyp& h = live_[ro_rows_[j]];
    const Cell& g = req.waypoints[h.wp];
    const int l1 = std::abs(h.cell[0] - g[0]) + std::abs(h.cell[1] - g[1]) + std::abs(h.cell[2] - g[2]);
    sro_limit_[q] = std::min(policy_->info().decode.rollout_slack_factor * l1 +
                                 policy_->info().decode.rollout_slack_moves, t_max_ - t - 1);
    sro_moves_[q].clear();
    sro_cells_[q].clear();
    sro_status_[q] = kRowFailed;
    sro_room_[q] = rollout_draft_max_;
    if (q < n && rank_begin == 0 && ro_reuse_row_[j] >= 0) {  // the rest of the parent's pass
      const std::array<int, 2>& span = ro_span_[ro_reuse_row_[j]];
      sro_moves_[q].assign(ro_moves_.begin() + span[0] + 1, ro_moves_.begin() + span[1]);
      sro_status_[q] = kRowDone;
      continue;
    }
    const int rank = rank_begin + q / n;
    const int m = sro_limit_[q] > 0
        ? choose(logits_.data() + static_cast<std::size_t>(ro_rows_[j]) * kNumLogits, h.cell,
                 h.fresh ? kNumMoves : h.prev, rank)
        : -1;
    if (m < 0) continue;
    sro_moves_[q].push_back(m);
    sro_cells_[q].push_back(Neighbour(h.cell, m));
    sro_status_[q] = sro_cells_[q].back() == g ? kRowDone : kRowActive;
  }
  // The cache holds, for every row still in it, the tokens of the states after moves 1..fed
  // (fed shared by all rows); a row's moves past fed + 1 were verified but not kept in the cache
  // (another row verified fewer) and are re-fed before its next draft.
  // Rows in calls of at most rollout_draft_rows_: row q = pass (rank_begin + q / n) of state
  // ro_rows_[q % n], its cache row starting as the beam's.
  for (int q0 = 0; q0 < rows; q0 += rollout_draft_rows_) {
  const int q1 = std::min(rows, q0 + rollout_draft_rows_);
  if (q0 > 0 || rank_begin > 0) {
    s = policy_->RestoreCache(ro_snapshot_);
    if (!s.ok()) return s;
  }
  sro_parents_.clear();
  sro_active_.clear();
  for (int q = q0; q < q1; ++q) {
    if (sro_status_[q] != kRowActive) continue;
    sro_parents_.push_back(ro_rows_[q % n]);
    sro_active_.push_back(q);  // cache row a until the first call
  }
  if (sro_active_.empty()) continue;
  s = policy_->ReorderCache(sro_parents_.data(), static_cast<int>(sro_parents_.size()));
  if (!s.ok()) return s;
  const int base = policy_->cache_len();
  int fed = 0;
  int cache_rows = static_cast<int>(sro_active_.size());
  for (;;) {
    // Drop the rows that ended from the cache (cache row a = sro_active_[a]).
    sro_keep_.clear();
    int k = 0;
    for (int a = 0; a < static_cast<int>(sro_active_.size()); ++a) {
      if (sro_status_[sro_active_[a]] == kRowActive) {
        sro_keep_.push_back(a);
        sro_active_[k++] = sro_active_[a];
      }
    }
    sro_active_.resize(k);
    if (k == 0) break;
    if (k != cache_rows) {
      s = policy_->ReorderCache(sro_keep_.data(), k);
      if (!s.ok()) return s;
      cache_rows = k;
    }
    // Tokens of row a: the states after moves fed+1 .. decided (verified), then drafted states
    // (Manhattan, never past the rollout's limit, a state on the sub-goal not fed).
    int n_tok = 1;
    for (int a = 0; a < k; ++a) {
      const int q = sro_active_[a];
      const int decided = static_cast<int>(sro_moves_[q].size());
      const int pending = std::min(decided - fed, max_tok);
      const int room = std::min({sro_room_[q], max_tok - pending, sro_limit_[q] - decided});
      const Hyp& h = live_[ro_rows_[q % n]];
      Hyp st = h;
      st.cell = sro_cells_[q][decided - 1];
      st.prev = sro_moves_[q][decided - 1];
      draft_.clear();
      draft_.push_back(st);
      if (room > 0) DraftManhattan(req, t + decided, room, &draft_);
      for (std::size_t d = 1; d < draft_.size(); ++d) {  // the draft goes on to the next leg
        if (draft_[d].cell == req.waypoints[h.wp]) {
          draft_.resize(d + 1);
          break;
        }
      }
      sro_draft_[q].clear();
      for (std::size_t d = 1; d < draft_.size(); ++d) sro_draft_[q].push_back(draft_[d].prev);
      int drafted_fed = static_cast<int>(draft_.size()) - 1;
      if (drafted_fed > 0 && draft_.back().cell == req.waypoints[h.wp]) --drafted_fed;
      sro_ntok_[q] = pending + drafted_fed;
      n_tok = std::max(n_tok, sro_ntok_[q]);
      for (int i = 0; i < sro_ntok_[q]; ++i) {
        if (i < pending) {
          st.cell = sro_cells_[q][fed + i];
          st.prev = sro_moves_[q][fed + i];
        } else {
          st = draft_[i - pending + 1];
        }
        FillFeatures(req, st, t + fed + 1 + i, &sro_feeds_[static_cast<std::size_t>(a) * max_tok + i]);
      }
    }
    // Pad every row to n_tok tokens with its last one (causal attention keeps padding out of the
    // real tokens' logits), row-major [k][n_tok].
    for (int a = 0; a < k; ++a) {
      const int q = sro_active_[a];
      for (int i = sro_ntok_[q]; i < n_tok; ++i) {
        sro_feeds_[static_cast<std::size_t>(a) * max_tok + i] =
            sro_feeds_[static_cast<std::size_t>(a) * max_tok + sro_ntok_[q] - 1];
      }
      if (a > 0) {
        std::copy(sro_feeds_.begin() + static_cast<std::ptrdiff_t>(a) * max_tok,
                  sro_feeds_.begin() + static_cast<std::ptrdiff_t>(a) * max_tok + n_tok,
                  sro_feeds_.begin() + static_cast<std::ptrdiff_t>(a) * n_tok);
      }
    }
    const auto t0 = Clock::now();
    s = policy_->StepTokens(sro_feeds_.data(), k, n_tok, sro_logits_.data(), nullptr);
    result->policy_ms += MsSince(t0);
    ++result->steps;
    ++result->rollout_calls;
    if (!s.ok()) return s;
    // Verify: token i of row a is the state after move fed+1+i; its argmax decides the next move.
    int min_true = n_tok;
    for (int a = 0; a < k; ++a) {
      const int q = sro_active_[a];
      const Cell& g = req.waypoints[live_[ro_rows_[q % n]].wp];
      std::vector<int>& mv = sro_moves_[q];
      std::vector<Cell>& cells = sro_cells_[q];
      const int decided_before = static_cast<int>(mv.size());
      int verified = sro_ntok_[q];
      for (int i = 0; i < sro_ntok_[q]; ++i) {
        const int len = fed + 1 + i;  // moves before the next one
        const int m = len < sro_limit_[q]
            ? choose(sro_logits_.data() + (static_cast<std::size_t>(a) * n_tok + i) * kNumLogits,
                     cells[len - 1], mv[len - 1], 0)
            : -1;
        if (m < 0) {  // a dead end, or past the limit
          sro_status_[q] = kRowFailed;
          verified = i + 1;
          break;
        }
        if (len < static_cast<int>(mv.size())) {  // re-fed: already decided
          if (mv[len] == m) continue;
          mv.resize(len);  // a near-tie decided the other way this time: the new call's answer
          cells.resize(len);
        }
        const int di = len - decided_before;  // index of this move in the draft
        const bool agrees = di >= 0 && di < static_cast<int>(sro_draft_[q].size()) && sro_draft_[q][di] == m;
        mv.push_back(m);
        cells.push_back(Neighbour(cells[len - 1], m));
        if (cells.back() == g) {
          sro_status_[q] = kRowDone;
          verified = i + 1;
          break;
        }
        if (!agrees) {
          verified = i + 1;
          break;
        }
      }
      sro_true_[q] = verified;
      // The next draft: twice the moves this call added (at least one), so a row whose rollout
      // keeps leaving the draft (a detour) feeds a few tokens instead of the full draft.
      sro_room_[q] = std::clamp(2 * (static_cast<int>(mv.size()) - decided_before), 1, rollout_draft_max_);
      if (sro_status_[q] == kRowActive) min_true = std::min(min_true, verified);
    }
    // Keep the tokens every remaining row verified.
    fed += min_true;
    s = policy_->TruncateCache(base + fed);
    if (!s.ok()) return s;
  }
  }
  return Status::Ok();
}

}  // namespace pathformer
