// Time parameterisation of a joint-space waypoint path within per-joint velocity and
// acceleration limits, sampled at the servo rate.
//
// Scheme (why: lattice waypoints are dense, ~20 mm apart, and stopping at each would be slow and
// jerky): the waypoints are joined by a C2 natural cubic spline q(s) in the cumulative joint-space
// chord length s, which passes exactly through every waypoint and turns gently where the polyline
// has corners. A TOPP-RA-style pass on a fine grid in s (backward: largest speed from which the
// end can still be reached at rest; forward: greedy maximal acceleration) then gives the
// near-time-optimal speed sdot(s) under |qd_i| <= v_i and |qdd_i| <= a_i, with
// qd = q'(s) sdot and qdd = q'(s) sddot + q''(s) sdot^2. Planning uses (1 - limit_margin) of the
// limits; the sampled output is then verified against the full limits (sample velocity and the
// finite difference of consecutive sample velocities) and uniformly slowed down if needed.
//
// Tolerances: the continuous trajectory passes through every waypoint (at waypoint_t_s); a servo
// sample lies within max_velocity * dt / 2 of it. Between waypoints the spline leaves the
// straight joint-space segment by max_deviation_rad (reported; ~0.016 rad p50 on lattice paths),
// so check the sampled q itself (CollisionChecker::CheckSampledPath, as MotionPlanner does): that
// is what will be executed.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pathformer/common/status.h"

namespace pathformer {

using Vector6d = Eigen::Matrix<double, 6, 1>;

struct JointLimits {
  Vector6d lower_rad = Vector6d::Constant(-1e9);
  Vector6d upper_rad = Vector6d::Constant(1e9);
  Vector6d max_velocity_rad_s = Vector6d::Constant(1e9);  // hardware (URDF) velocity limit
  // Reads the six revolute joints' position and velocity limits from a URDF.
  static Status FromUrdf(const std::string& urdf_path, JointLimits* out);
};

// Samples at t_s[n] = n / servo_rate_hz, n = 0..N; q/qd in rad, rad/s; qd[0] = qd[N] = 0,
// q[0] = first waypoint, q[N] = last waypoint.
struct TimedTrajectory {
  std::vector<double> t_s;
  std::vector<Vector6d> q;
  std::vector<Vector6d> qd;
  std::vector<double> waypoint_t_s;  // time the trajectory passes each input waypoint
  double duration_s = 0.0;
  // Largest Euclidean joint-space distance of the smoothed path from the straight segment
  // between the same two waypoints (the geometry CollisionChecker::CheckPath verified).
  double max_deviation_rad = 0.0;
  size_t size() const { return t_s.size(); }
};

class TrajectoryTimer {
 public:
  struct Config {
    // Per-joint limits used for planning. 2.14 rad/s (~123 deg/s) keeps headroom below the
    // hardware 3.14 rad/s; 8 rad/s^2 is a moderate value the Lite 6 reaches comfortably at
    // payloads under 0.5 kg (UFactory's joint acceleration limit is far higher).
    Vector6d max_velocity_rad_s = Vector6d::Constant(2.14);
    Vector6d max_acceleration_rad_s2 = Vector6d::Constant(8.0);
    double servo_rate_hz = 250.0;
    // URDF for the joint limits in Create(config, out); empty = PATHFORMER_DEFAULT_URDF.
    std::string urdf_path;
    // Grid step along the chord parameter for the speed profile (rad of joint-space length).
    double path_step_rad = 0.002;
    // Planning headroom: plan at (1 - limit_margin) of the limits so the sampled output rarely
    // needs the final uniform slow-down.
    double limit_margin = 0.01;
    // Consecutive waypoints closer than this (inf-norm) are merged.
    double duplicate_tolerance_rad = 1e-6;
    // Waypoints may exceed the joint limits by this much (round-off from IK).
    double joint_limit_tolerance_rad = 1e-9;
    double max_duration_s = 600.0;
  };

  static Status Create(const Config& config, std::unique_ptr<TrajectoryTimer>* out);
  static Status Create(const Config& config, const JointLimits& limits,
                       std::unique_ptr<TrajectoryTimer>* out);

  // One smooth pass through all waypoints (a natural spline in the chord parameter), except where
  // that spline would leave a joint limit next to a waypoint: the trajectory then comes to rest at
  // that waypoint and continues from it (the waypoints are inside the limits, so splitting always
  // ends inside them). Errors: kInvalidArgument for an empty path or non-finite values,
  // kOutOfRange for waypoints outside the joint limits or an over-long duration.
  Status Time(const std::vector<Vector6d>& q_waypoints, TimedTrajectory* out) const;

  const Config& config() const { return config_; }
  const JointLimits& limits() const { return limits_; }

 private:
  TrajectoryTimer(const Config& config, const JointLimits& limits) : config_(config), limits_(limits) {}
  // The single smooth pass; when its spline leaves a joint limit, *split_waypoint is the interior
  // waypoint to stop at (-1 when there is none) and the status is kOutOfRange.
  Status TimeSmooth(const std::vector<Vector6d>& q_waypoints, TimedTrajectory* out,
                    int* split_waypoint) const;
  Config config_;
  JointLimits limits_;
};

}  // namespace pathformer
