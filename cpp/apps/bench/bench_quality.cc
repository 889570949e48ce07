#include "bench_quality.h"

#include <algorithm>
#include <cmath>

namespace pathformer::bench {

void AddSegmentQuality(const RobotModel& model, const std::vector<Vector6d>& waypoints, const TimedTrajectory& timed,
                       double servo_rate_hz, PathQuality* q) {
  const std::size_t n = timed.q.size();
  Eigen::Isometry3d T;
  Eigen::Vector3d p_prev = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    if (model.Forward(timed.q[i], &T).ok()) {
      if (i > 0) q->tcp_length_m += (T.translation() - p_prev).norm();
      p_prev = T.translation();
    }
    if (i > 0) q->joint_length_rad += (timed.q[i] - timed.q[i - 1]).norm();
  }
  for (std::size_t i = 0; i + 2 < timed.qd.size(); ++i) {
    const Vector6d jerk = (timed.qd[i + 2] - 2.0 * timed.qd[i + 1] + timed.qd[i]) * (servo_rate_hz * servo_rate_hz);
    q->max_jerk_rad_s3 = std::max(q->max_jerk_rad_s3, jerk.cwiseAbs().maxCoeff());
  }
  // Turns of the waypoint polyline (repeated waypoints skipped).
  const double cos_turn = std::cos(kTurnDeg * M_PI / 180.0);
  Vector6d prev_dir = Vector6d::Zero();
  bool have_dir = false;
  for (std::size_t i = 1; i < waypoints.size(); ++i) {
    const Vector6d d = waypoints[i] - waypoints[i - 1];
    const double len = d.norm();
    if (len < 1e-9) continue;
    const Vector6d dir = d / len;
    if (have_dir && dir.dot(prev_dir) < cos_turn) ++q->direction_changes;
    prev_dir = dir;
    have_dir = true;
  }
}

Json Distribution(const std::vector<double>& values) {
  Json j = Summary(values);
  if (!values.empty()) j["p95"] = Round(Percentile(values, 95.0));
  return j;
}

void QualityComparison::Add(const PathQuality& ours, const PathQuality& ompl) {
  const double a[4] = {ours.tcp_length_m, ours.joint_length_rad, static_cast<double>(ours.direction_changes),
                       ours.max_jerk_rad_s3};
  const double b[4] = {ompl.tcp_length_m, ompl.joint_length_rad, static_cast<double>(ompl.direction_changes),
                       ompl.max_jerk_rad_s3};
  for (int k = 0; k < 4; ++k) {
    ours_[k].push_back(a[k]);
    ompl_[k].push_back(b[k]);
  }
  if (ompl.tcp_length_m > 0.0) tcp_ratio_.push_back(ours.tcp_length_m / ompl.tcp_length_m);
  if (ompl.joint_length_rad > 0.0) joint_ratio_.push_back(ours.joint_length_rad / ompl.joint_length_rad);
}

Json QualityComparison::ToJson() const {
  static const char* kNames[4] = {"tcp_length_m", "joint_length_rad", "direction_changes", "max_jerk_rad_s3"};
  Json ours, ompl;
  for (int k = 0; k < 4; ++k) {
    ours[kNames[k]] = Distribution(ours_[k]);
    ompl[kNames[k]] = Distribution(ompl_[k]);
  }
  auto at_most = [](const std::vector<double>& r) {
    int n = 0;
    for (double v : r) n += v <= 1.0 ? 1 : 0;
    return Rate(n, static_cast<int>(r.size()));
  };
  return {{"source", "requests both planners solved; each executed motion timed by the runtime's TrajectoryTimer "
                     "(OMPL's simplified path resampled every 0.02 rad first)"},
          {"definitions",
           {{"tcp_length_m", "TCP Cartesian path length over the 250 Hz servo samples"},
            {"joint_length_rad", "joint-space Euclidean path length over the servo samples"},
            {"direction_changes", "interior joint waypoints where the waypoint polyline turns by more than 10 deg"},
            {"max_jerk_rad_s3", "largest joint jerk: second difference of the sampled joint velocities"}}},
          {"requests", ours_[0].size()},
          {"ours", ours},
          {"ompl_simplified", ompl},
          {"ours_over_ompl_tcp_length", Distribution(tcp_ratio_)},
          {"ours_over_ompl_joint_length", Distribution(joint_ratio_)},
          {"share_ours_tcp_length_at_most_ompl", at_most(tcp_ratio_)},
          {"share_ours_joint_length_at_most_ompl", at_most(joint_ratio_)}};
}

}  // namespace pathformer::bench
