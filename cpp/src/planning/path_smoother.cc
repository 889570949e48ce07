#include "pathformer/planning/path_smoother.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

namespace pathformer {
namespace {

// Visits the supercover of the segment between the centres of a and b, from a. In cell units the
// segment is a + t d, t in [0, 1], d = b - a integer. On an axis with n = |d| > 0 it crosses the
// cube boundaries at t = (2k - 1) / (2n), k = 1..n; on an axis with d = 0 it stays on the cubes'
// mid-plane and touches no boundary. Crossings of several axes at the same t (compared exactly,
// in integers) put the segment on an edge or corner: every cube around it is visited. visit(c)
// returns false to stop; Traverse then returns false.
template <class Visit>
bool Traverse(const Cell& a, const Cell& b, Visit&& visit) {
  int64_t n[3], step[3], k[3];
  for (int i = 0; i < 3; ++i) {
    const int d = b[i] - a[i];
    n[i] = std::abs(d);
    step[i] = d > 0 ? 1 : -1;
    k[i] = 1;
  }
  Cell c = a;
  if (!visit(c)) return false;
  for (;;) {
    // The earliest next crossing: t_i = (2 k_i - 1) / (2 n_i); t_i < t_j <=> (2k_i - 1) n_j < (2k_j - 1) n_i.
    int best = -1;
    for (int i = 0; i < 3; ++i) {
      if (k[i] > n[i]) continue;
      if (best < 0 || (2 * k[i] - 1) * n[best] < (2 * k[best] - 1) * n[i]) best = i;
    }
    if (best < 0) return true;
    int tied[3], n_tied = 0;
    for (int i = 0; i < 3; ++i) {
      if (k[i] <= n[i] && (2 * k[i] - 1) * n[best] == (2 * k[best] - 1) * n[i]) tied[n_tied++] = i;
    }
    // Every cube that shares the crossing point: c moved along each non-empty subset of the tied
    // axes, the full subset (the next cell) last.
    const int full = (1 << n_tied) - 1;
    for (int mask = 1; mask <= full; ++mask) {
      Cell e = c;
      for (int t = 0; t < n_tied; ++t) {
        if (mask & (1 << t)) e[tied[t]] += static_cast<int>(step[tied[t]]);
      }
      if (!visit(e)) return false;
      if (mask == full) c = e;
    }
    for (int t = 0; t < n_tied; ++t) ++k[tied[t]];
  }
}

}  // namespace

PathSmoother::PathSmoother(const LatticeSpec& lattice, const Config& config) : lattice_(lattice), config_(config) {}

void PathSmoother::SupercoverCells(const Cell& a, const Cell& b, std::vector<Cell>* out) {
  out->clear();
  Traverse(a, b, [&](const Cell& c) {
    out->push_back(c);
    return true;
  });
}

bool PathSmoother::SegmentClear(const std::vector<uint8_t>& free, CellFilter* allowed, const Cell& a,
                                const Cell& b) const {
  const bool tcp_free = Traverse(a, b, [&](const Cell& c) {
    return lattice_.in_bounds(c) && free[lattice_.flat(c)] != 0;
  });
  if (!tcp_free) return false;
  if (allowed == nullptr) return true;
  return Traverse(a, b, [&](const Cell& c) { return allowed->Allowed(lattice_.flat(c)); });
}

Status PathSmoother::CheckPath(const std::vector<uint8_t>& free, const std::vector<Cell>& path) const {
  if (static_cast<int>(free.size()) != lattice_.num_cells()) return InvalidArgument("path smoother: free mask has the wrong size");
  for (const Cell& c : path) {
    if (!lattice_.in_bounds(c)) return InvalidArgument("path smoother: cell " + CellText(c) + " is outside the lattice");
  }
  return Status::Ok();
}

Status PathSmoother::Smooth(const std::vector<uint8_t>& free, CellFilter* allowed, const std::vector<Cell>& path,
                            const std::vector<int>& fixed, std::vector<int>* corners) {
  corners->clear();
  if (path.empty()) return Status::Ok();
  Status s = CheckPath(free, path);
  if (!s.ok()) return s;
  const int n = static_cast<int>(path.size());
  for (int f : fixed) {
    if (f < 0 || f >= n) return InvalidArgument("path smoother: fixed index " + std::to_string(f) + " outside the path");
  }
  std::vector<int> cuts(fixed);
  cuts.push_back(n - 1);
  std::sort(cuts.begin(), cuts.end());
  corners->push_back(0);
  int lo = 0;
  for (int hi : cuts) {
    if (hi <= lo) continue;
    if (!(s = SmoothLeg(free, allowed, path, lo, hi, corners)).ok()) return s;
    lo = hi;
  }
  return Status::Ok();
}

Status PathSmoother::SmoothLeg(const std::vector<uint8_t>& free, CellFilter* allowed, const std::vector<Cell>& path,
                               int lo, int hi, std::vector<int>* corners) {
  const int n = static_cast<int>(path.size());
  if (lo < 0 || hi >= n || lo >= hi) {
    return InvalidArgument("path smoother: leg [" + std::to_string(lo) + ", " + std::to_string(hi) + "] of a " +
                           std::to_string(n) + "-cell path");
  }
  if (static_cast<int>(free.size()) != lattice_.num_cells()) return InvalidArgument("path smoother: free mask has the wrong size");
  for (int i = lo; i <= hi; ++i) {
    if (!lattice_.in_bounds(path[i])) return InvalidArgument("path smoother: cell " + CellText(path[i]) + " is outside the lattice");
  }
  const int span = config_.max_span_steps > 0 ? config_.max_span_steps : hi - lo;
  if (config_.method == Config::Method::kGreedy) {
    // From each corner, the farthest cell of the leg it sees; the next cell when none farther does
    // (the path's own step is always taken as it is).
    int i = lo;
    while (i < hi) {
      int next = i + 1;
      for (int j = std::min(hi, i + span); j > i + 1; --j) {
        if (SegmentClear(free, allowed, path[i], path[j])) {
          next = j;
          break;
        }
      }
      corners->push_back(next);
      i = next;
    }
    return Status::Ok();
  }
  // kShortest: dist_[j] = the shortest chain lo -> j over clear segments and the path's steps.
  const int m = hi - lo + 1;
  if (static_cast<int>(dist_.size()) < m) {
    dist_.resize(m);
    prev_.resize(m);
    chain_.resize(m);
  }
  auto centre_dist = [&](int a, int b) {
    const double dx = path[b][0] - path[a][0], dy = path[b][1] - path[a][1], dz = path[b][2] - path[a][2];
    return std::sqrt(dx * dx + dy * dy + dz * dz);
  };
  dist_[0] = 0.0;
  prev_[0] = -1;
  for (int j = 1; j < m; ++j) {
    dist_[j] = dist_[j - 1] + centre_dist(lo + j - 1, lo + j);
    prev_[j] = j - 1;
    for (int i = std::max(0, j - span); i + 1 < j; ++i) {
      const double d = dist_[i] + centre_dist(lo + i, lo + j);
      // Only a strictly shorter chain pays for the segment test.
      if (d < dist_[j] - 1e-9 && SegmentClear(free, allowed, path[lo + i], path[lo + j])) {
        dist_[j] = d;
        prev_[j] = i;
      }
    }
  }
  int len = 0;
  for (int j = m - 1; j > 0; j = prev_[j]) chain_[len++] = lo + j;
  for (int k = len - 1; k >= 0; --k) corners->push_back(chain_[k]);
  return Status::Ok();
}

}  // namespace pathformer
