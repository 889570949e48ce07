// pathformer_bench: the collision section. Every successful plan's executed motion (its
// segments' timed samples) is checked again on its own: timed, with and without the sliced
// broad phase (same verdicts expected), and its joint polyline through the waypoints for
// comparison, and with the bounded check (BoundedPathChecker) segment by segment against the
// dense one. A returned plan that collides here is a planner bug, counted and reported.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "bench_runtime.h"
#include "bench_stats.h"

namespace pathformer::bench {

class PlanCollisionCheck {
 public:
  // Checks plan (returned by a planner as collision free); id names it in progress messages.
  void Measure(BenchRuntime& rt, const MotionPlan& plan, const std::string& id);
  Json ToJson() const;  // the "collision" section

 private:
  std::vector<double> check_ms_, check_configs_, check_unsliced_ms_;
  int check_unsliced_mismatch_ = 0;  // must stay 0: the slices are exact
  std::vector<std::array<int, 3>> seg_results_;
  int plans_failing_check_ = 0;  // must stay 0
  int polyline_collides_ = 0;    // the waypoint polyline touches something the executed spline misses
  std::vector<double> bounded_ms_, bounded_configs_;
  int dense_only_ = 0;    // segments the dense check finds colliding and the bounded one free: must stay 0
  int bounded_only_ = 0;  // segments the bounded check flags and the dense one passes
};

}  // namespace pathformer::bench
