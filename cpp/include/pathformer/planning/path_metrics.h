// The paper's per-trajectory metrics, a line-by-line port of python_train/pathformer/metrics.py
// (the single definition; the C++ evaluator writes predictions.jsonl so Python can re-score it).
// Paths exclude the start cell. Averages are macro (over trajectories) and use numpy's pairwise
// summation, so metrics.json values equal those of `pathformer eval` bit for bit.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pathformer/lattice/lattice_spec.h"

namespace pathformer {

double StepwiseAccuracy(const std::vector<Cell>& pred, const std::vector<Cell>& gt);
// (precision, recall, f1) over the cell sets.
void PrecisionRecallF1(const std::vector<Cell>& pred, const std::vector<Cell>& gt, double* precision,
                       double* recall, double* f1);
// Every step unit-adjacent from the start on, every cell inside the lattice box.
bool IsValidPath(const Cell& start, const std::vector<Cell>& pred, const LatticeSpec& lattice);
// Every cell inside the lattice and free (free == nullptr: true).
bool IsCollisionFree(const std::vector<Cell>& pred, const std::vector<std::uint8_t>* free,
                     const LatticeSpec& lattice);
// Waypoints visited in order (as a subsequence) and the path ends on the last one.
bool VisitsWaypoints(const std::vector<Cell>& pred, const std::vector<Cell>& waypoints);
// valid && collision-free && visits the waypoints: the success criterion.
bool IsSuccessfulPath(const Cell& start, const std::vector<Cell>& pred,
                      const std::vector<Cell>& waypoints, const std::vector<std::uint8_t>* free,
                      const LatticeSpec& lattice);
// "none" | "E1" | "E2" | "E3" | "other" (first divergence category).
std::string ErrorType(const Cell& start, const std::vector<Cell>& pred, const std::vector<Cell>& gt,
                      bool success);

struct TrajectoryScore {
  double stepwise = 0.0, precision = 0.0, recall = 0.0, f1 = 0.0;
  // valid: legal w.r.t. the decoder's masks, IsValidPath && IsCollisionFree (pathformer.metrics
  // is_valid); collision_free: the free-space part alone; success: valid && VisitsWaypoints.
  bool valid = false, collision_free = false, success = false;
  std::optional<double> length_ratio;  // |pred| / |gt| over successes with a non-empty gt
  std::string error;
};

TrajectoryScore ScoreTrajectory(const Cell& start, const std::vector<Cell>& waypoints,
                                const std::vector<Cell>& pred, const std::vector<Cell>& gt,
                                const std::vector<std::uint8_t>* free, const LatticeSpec& lattice);

// pathformer.metrics.aggregate: {"n", "stepwise_accuracy", ..., "errors": {...}}; {"n": 0} if empty.
nlohmann::json AggregateScores(const std::vector<TrajectoryScore>& scores);

}  // namespace pathformer
