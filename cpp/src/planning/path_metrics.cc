#include "pathformer/planning/path_metrics.h"

#include <algorithm>
#include <cstdlib>
#include <iterator>

namespace pathformer {
namespace {

std::vector<Cell> SortedUnique(const std::vector<Cell>& v) {
  std::vector<Cell> s = v;
  std::sort(s.begin(), s.end());
  s.erase(std::unique(s.begin(), s.end()), s.end());
  return s;
}

Cell Diff(const Cell& a, const Cell& b) { return {b[0] - a[0], b[1] - a[1], b[2] - a[2]}; }

// numpy's pairwise summation (8 accumulators over blocks of <= 128), so that the means below are
// bit-identical to np.mean over the same list in pathformer.metrics.aggregate.
double PairwiseSum(const double* a, std::size_t n) {
  if (n < 8) {
    double r = 0.0;
    for (std::size_t i = 0; i < n; ++i) r += a[i];
    return r;
  }
  if (n <= 128) {
    double r[8];
    for (int j = 0; j < 8; ++j) r[j] = a[j];
    std::size_t i = 8;
    for (; i < n - (n % 8); i += 8) {
      for (int j = 0; j < 8; ++j) r[j] += a[i + j];
    }
    double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += a[i];
    return res;
  }
  std::size_t n2 = n / 2;
  n2 -= n2 % 8;
  return PairwiseSum(a, n2) + PairwiseSum(a + n2, n - n2);
}

double NumpyMean(const std::vector<double>& v) {
  return PairwiseSum(v.data(), v.size()) / static_cast<double>(v.size());
}

}  // namespace

double StepwiseAccuracy(const std::vector<Cell>& pred, const std::vector<Cell>& gt) {
  const std::size_t denom = std::max(pred.size(), gt.size());
  if (denom == 0) return 1.0;
  std::size_t hits = 0;
  for (std::size_t t = 0; t < std::min(pred.size(), gt.size()); ++t) hits += pred[t] == gt[t];
  return static_cast<double>(hits) / static_cast<double>(denom);
}

void PrecisionRecallF1(const std::vector<Cell>& pred, const std::vector<Cell>& gt, double* precision,
                       double* recall, double* f1) {
  const std::vector<Cell> sp = SortedUnique(pred), sg = SortedUnique(gt);
  std::vector<Cell> inter;
  std::set_intersection(sp.begin(), sp.end(), sg.begin(), sg.end(), std::back_inserter(inter));
  const double n = static_cast<double>(inter.size());
  *precision = sp.empty() ? 0.0 : n / sp.size();
  *recall = sg.empty() ? 0.0 : n / sg.size();
  *f1 = *precision + *recall > 0 ? 2 * *precision * *recall / (*precision + *recall) : 0.0;
}

bool IsValidPath(const Cell& start, const std::vector<Cell>& pred, const LatticeSpec& lattice) {
  Cell prev = start;
  for (const Cell& c : pred) {
    if (!lattice.in_bounds(c)) return false;
    const Cell d = Diff(prev, c);
    if (std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2]) != 1) return false;
    prev = c;
  }
  return true;
}

bool IsCollisionFree(const std::vector<Cell>& pred, const std::vector<std::uint8_t>* free,
                     const LatticeSpec& lattice) {
  if (free == nullptr) return true;
  for (const Cell& c : pred) {
    if (!lattice.in_bounds(c) || !(*free)[lattice.flat(c)]) return false;
  }
  return true;
}

bool VisitsWaypoints(const std::vector<Cell>& pred, const std::vector<Cell>& waypoints) {
  if (waypoints.empty()) return pred.empty();
  if (pred.empty() || pred.back() != waypoints.back()) return false;
  std::size_t k = 0;
  for (const Cell& c : pred) {
    if (k < waypoints.size() && c == waypoints[k]) ++k;
  }
  return k == waypoints.size();
}

bool IsSuccessfulPath(const Cell& start, const std::vector<Cell>& pred,
                      const std::vector<Cell>& waypoints, const std::vector<std::uint8_t>* free,
                      const LatticeSpec& lattice) {
  return IsValidPath(start, pred, lattice) && IsCollisionFree(pred, free, lattice) &&
         VisitsWaypoints(pred, waypoints);
}

std::string ErrorType(const Cell& start, const std::vector<Cell>& p, const std::vector<Cell>& g,
                      bool success) {
  if (p == g) return "none";
  std::size_t t = 0;
  while (t < std::min(p.size(), g.size()) && p[t] == g[t]) ++t;
  if (t == p.size() && p.size() < g.size()) return "E1";
  if (t < p.size() && t + 1 < g.size() && t + 1 < p.size()) {
    const Cell prev = t == 0 ? start : p[t - 1];
    const Cell gm0 = Diff(prev, g[t]), gm1 = Diff(g[t], g[t + 1]);
    const Cell pm0 = Diff(prev, p[t]), pm1 = Diff(p[t], p[t + 1]);
    if (pm0 == gm1 && pm1 == gm0 && p[t + 1] == g[t + 1]) return "E2";
  }
  return success ? "E3" : "other";
}

TrajectoryScore ScoreTrajectory(const Cell& start, const std::vector<Cell>& waypoints,
                                const std::vector<Cell>& pred, const std::vector<Cell>& gt,
                                const std::vector<std::uint8_t>* free, const LatticeSpec& lattice) {
  TrajectoryScore s;
  s.stepwise = StepwiseAccuracy(pred, gt);
  PrecisionRecallF1(pred, gt, &s.precision, &s.recall, &s.f1);
  s.collision_free = IsCollisionFree(pred, free, lattice);
  // valid: legal w.r.t. the decoder's masks (adjacent, in the box, free where a mask is given).
  s.valid = IsValidPath(start, pred, lattice) && s.collision_free;
  s.success = s.valid && VisitsWaypoints(pred, waypoints);
  if (s.success && !gt.empty()) {
    s.length_ratio = static_cast<double>(pred.size()) / static_cast<double>(gt.size());
  }
  s.error = ErrorType(start, pred, gt, s.success);
  return s;
}

nlohmann::json AggregateScores(const std::vector<TrajectoryScore>& scores) {
  nlohmann::json out;
  const std::size_t n = scores.size();
  out["n"] = n;
  if (n == 0) return out;
  std::vector<double> buf(n);
  auto mean = [&](auto get) {
    for (std::size_t i = 0; i < n; ++i) buf[i] = static_cast<double>(get(scores[i]));
    return NumpyMean(buf);
  };
  out["stepwise_accuracy"] = mean([](const TrajectoryScore& s) { return s.stepwise; });
  out["precision"] = mean([](const TrajectoryScore& s) { return s.precision; });
  out["recall"] = mean([](const TrajectoryScore& s) { return s.recall; });
  out["f1"] = mean([](const TrajectoryScore& s) { return s.f1; });
  out["valid_rate"] = mean([](const TrajectoryScore& s) { return s.valid; });
  out["collision_free_rate"] = mean([](const TrajectoryScore& s) { return s.collision_free; });
  out["success_rate"] = mean([](const TrajectoryScore& s) { return s.success; });
  std::vector<double> ratios;
  for (const TrajectoryScore& s : scores) {
    if (s.length_ratio) ratios.push_back(*s.length_ratio);
  }
  out["length_ratio"] = ratios.empty() ? nlohmann::json(nullptr) : nlohmann::json(NumpyMean(ratios));
  out["exact_match_rate"] = mean([](const TrajectoryScore& s) { return s.error == "none"; });
  nlohmann::json errors;
  for (const char* k : {"E1", "E2", "E3", "other"}) {
    errors[k] = std::count_if(scores.begin(), scores.end(),
                              [k](const TrajectoryScore& s) { return s.error == k; });
  }
  out["errors"] = errors;
  return out;
}

}  // namespace pathformer
