// pathformer_bench: path quality of a timed joint-space motion, measured the same way for every
// planner (ours and OMPL's simplified RRTConnect), on what would be executed:
//   - tcp_length_m: the TCP's Cartesian path length over the servo samples (forward kinematics);
//   - joint_length_rad: the joint-space (Euclidean) path length over the servo samples;
//   - direction_changes: interior joint waypoints where the waypoint polyline turns by more than
//     kTurnDeg (collinear resampling adds none);
//   - max_jerk_rad_s3: the largest joint jerk, the second difference of the sampled joint
//     velocities at the servo rate, over every sample of every segment.
#pragma once

#include <vector>

#include "bench_stats.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/trajectory/trajectory_timer.h"

namespace pathformer::bench {

constexpr double kTurnDeg = 10.0;

struct PathQuality {
  double tcp_length_m = 0.0;
  double joint_length_rad = 0.0;
  int direction_changes = 0;
  double max_jerk_rad_s3 = 0.0;
};

// One segment: its joint waypoints and its timing (at rest at both ends). Segments add up.
void AddSegmentQuality(const RobotModel& model, const std::vector<Vector6d>& waypoints, const TimedTrajectory& timed,
                       double servo_rate_hz, PathQuality* q);

// Both planners' quality on the requests both solved, and ours over OMPL's per request.
class QualityComparison {
 public:
  void Add(const PathQuality& ours, const PathQuality& ompl);
  Json ToJson() const;

 private:
  std::vector<double> ours_[4], ompl_[4], tcp_ratio_, joint_ratio_;
};

// {"n", "p50", "p95", "p99", "max", "mean"}: a distribution (Summary with the 95th percentile).
Json Distribution(const std::vector<double>& values);

}  // namespace pathformer::bench
