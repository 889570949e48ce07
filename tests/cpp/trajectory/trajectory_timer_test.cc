#include "pathformer/trajectory/trajectory_timer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

std::unique_ptr<TrajectoryTimer> MakeTimer(TrajectoryTimer::Config config = {}) {
  std::unique_ptr<TrajectoryTimer> timer;
  const Status s = TrajectoryTimer::Create(config, &timer);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return timer;
}

// Everything a consumer relies on, for any trajectory.
void ExpectValid(const TimedTrajectory& traj, const std::vector<Vector6d>& waypoints, const TrajectoryTimer& timer) {
  const auto& c = timer.config();
  const double dt = 1.0 / c.servo_rate_hz;
  ASSERT_GE(traj.size(), 1u);
  ASSERT_EQ(traj.q.size(), traj.size());
  ASSERT_EQ(traj.qd.size(), traj.size());
  ASSERT_EQ(traj.waypoint_t_s.size(), waypoints.size());
  EXPECT_EQ(traj.t_s.front(), 0.0);
  EXPECT_NEAR(traj.duration_s, traj.t_s.back(), 1e-12);
  // Start and end at rest, on the first and last waypoint.
  EXPECT_EQ(traj.qd.front().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(traj.qd.back().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LE((traj.q.front() - waypoints.front()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((traj.q.back() - waypoints.back()).cwiseAbs().maxCoeff(), 1e-12);
  double max_v_ratio = 0.0, max_a_ratio = 0.0;
  for (size_t n = 0; n < traj.size(); ++n) {
    EXPECT_NEAR(traj.t_s[n], n * dt, 1e-12);  // exactly the servo grid (up to round-off)
    ASSERT_TRUE(traj.q[n].allFinite() && traj.qd[n].allFinite());
    for (int i = 0; i < 6; ++i) {
      ASSERT_LE(std::abs(traj.qd[n][i]), c.max_velocity_rad_s[i] + 1e-9) << "sample " << n << " joint " << i;
      ASSERT_GE(traj.q[n][i], timer.limits().lower_rad[i] - 1e-9);
      ASSERT_LE(traj.q[n][i], timer.limits().upper_rad[i] + 1e-9);
      max_v_ratio = std::max(max_v_ratio, std::abs(traj.qd[n][i]) / c.max_velocity_rad_s[i]);
    }
    if (n + 1 < traj.size()) {
      const Vector6d acc = (traj.qd[n + 1] - traj.qd[n]) / dt;
      // Mean velocity over the step (from positions) also respects the limit and agrees with qd.
      const Vector6d mean_v = (traj.q[n + 1] - traj.q[n]) / dt;
      for (int i = 0; i < 6; ++i) {
        ASSERT_LE(std::abs(acc[i]), c.max_acceleration_rad_s2[i] + 1e-9) << "sample " << n << " joint " << i;
        ASSERT_LE(std::abs(mean_v[i]), c.max_velocity_rad_s[i] * (1.0 + 1e-3)) << "sample " << n;
        ASSERT_NEAR(mean_v[i], 0.5 * (traj.qd[n][i] + traj.qd[n + 1][i]), 0.5 * c.max_acceleration_rad_s2[i] * dt);
        max_a_ratio = std::max(max_a_ratio, std::abs(acc[i]) / c.max_acceleration_rad_s2[i]);
      }
    }
  }
  // Every waypoint is passed: some sample lies within half a step of travel of it, in order.
  const double tol = 0.5 * c.max_velocity_rad_s.maxCoeff() * dt + 1e-9;
  double prev_t = -1.0;
  for (size_t k = 0; k < waypoints.size(); ++k) {
    double best = 1e9;
    size_t best_n = 0;
    for (size_t n = 0; n < traj.size(); ++n) {
      const double d = (traj.q[n] - waypoints[k]).cwiseAbs().maxCoeff();
      if (d < best) best = d, best_n = n;
    }
    EXPECT_LE(best, tol) << "waypoint " << k;
    EXPECT_GE(traj.waypoint_t_s[k], prev_t);
    prev_t = traj.waypoint_t_s[k];
    // The reported passing time is where the trajectory is near the waypoint.
    const size_t n_at = std::min(traj.size() - 1, static_cast<size_t>(std::llround(traj.waypoint_t_s[k] / dt)));
    EXPECT_LE((traj.q[n_at] - waypoints[k]).cwiseAbs().maxCoeff(), tol) << "waypoint " << k << " best " << best_n;
  }
  std::printf("  %zu waypoints -> %zu samples, %.3f s, max |qd|/v %.4f, max |qdd|/a %.4f, deviation %.5f rad\n",
              waypoints.size(), traj.size(), traj.duration_s, max_v_ratio, max_a_ratio, traj.max_deviation_rad);
}

// Minimum time of a rest-to-rest straight move: the joint with the largest displacement / limit
// dominates, since all joints move proportionally along the line.
double AnalyticStraightTime(const Vector6d& delta, const TrajectoryTimer::Config& c) {
  const double L = delta.norm();
  double v = 1e18, a = 1e18;  // path speed and acceleration limits
  for (int i = 0; i < 6; ++i) {
    const double frac = std::abs(delta[i]) / L;
    if (frac < 1e-12) continue;
    v = std::min(v, c.max_velocity_rad_s[i] / frac);
    a = std::min(a, c.max_acceleration_rad_s2[i] / frac);
  }
  return L >= v * v / a ? L / v + v / a : 2.0 * std::sqrt(L / a);
}

TEST(TrajectoryTimer, LongStraightMoveIsNearTheTrapezoidMinimum) {
  auto timer = MakeTimer();
  ASSERT_TRUE(timer);
  Vector6d q0 = Vector6d::Zero(), q1 = Vector6d::Zero();
  q0 << -1.5, -0.5, 0.2, -1.0, -0.3, 0.0;
  q1 << 1.5, 0.5, 1.7, 1.0, 0.3, 2.5;
  TimedTrajectory traj;
  const Status s = timer->Time({q0, q1}, &traj);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ExpectValid(traj, {q0, q1}, *timer);
  const double t_min = AnalyticStraightTime(q1 - q0, timer->config());
  std::printf("  straight move: %.4f s, analytic minimum %.4f s\n", traj.duration_s, t_min);
  EXPECT_GE(traj.duration_s, t_min - 1.0 / 250.0);
  EXPECT_LE(traj.duration_s, 1.015 * t_min + 2.0 / 250.0);  // 1 % planning margin + rounding
  // It actually cruises at the velocity limit of the dominant joint (joint1, 3 rad at 2.14).
  double peak = 0.0;
  for (const auto& qd : traj.qd) peak = std::max(peak, std::abs(qd[0]));
  EXPECT_GT(peak, 0.98 * 2.14);
}

TEST(TrajectoryTimer, ShortMoveIsTriangular) {
  auto timer = MakeTimer();
  Vector6d q0 = Vector6d::Zero(), q1 = Vector6d::Zero();
  q1[2] = 0.1;  // 0.1 rad < v^2 / a = 0.57 rad: never reaches cruise speed
  TimedTrajectory traj;
  ASSERT_TRUE(timer->Time({q0, q1}, &traj).ok());
  ExpectValid(traj, {q0, q1}, *timer);
  const double t_min = AnalyticStraightTime(q1 - q0, timer->config());
  EXPECT_NEAR(traj.duration_s, t_min, 0.015 * t_min + 2.0 / 250.0);
}

// A staircase in joint space like consecutive lattice moves: dense waypoints, many corners.
std::vector<Vector6d> Staircase(int n, double step) {
  std::vector<Vector6d> path;
  Vector6d q = Vector6d::Zero();
  q[2] = 0.5;
  for (int k = 0; k < n; ++k) {
    path.push_back(q);
    const int axis = (k / 4) % 2 == 0 ? 1 : 2;  // four moves along one joint, then four along another
    q[axis] += step;
    q[0] += 0.3 * step;
  }
  return path;
}

TEST(TrajectoryTimer, DenseWaypointsFlowWithoutStopping) {
  auto timer = MakeTimer();
  const std::vector<Vector6d> path = Staircase(60, 0.03);
  TimedTrajectory traj;
  const auto t0 = std::chrono::steady_clock::now();
  const Status s = timer->Time(path, &traj);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(s.ok()) << s.ToString();
  std::printf("  Time(60 waypoints): %.2f ms\n", ms);
  ExpectValid(traj, path, *timer);
  // Stop-at-every-waypoint would take at least 59 triangular moves of 0.03 rad each.
  Vector6d step = Vector6d::Zero();
  step[1] = 0.03;
  step[0] = 0.009;
  const double stop_and_go = 59 * AnalyticStraightTime(step, timer->config());
  std::printf("  staircase: %.3f s vs stop-and-go %.3f s\n", traj.duration_s, stop_and_go);
  EXPECT_LT(traj.duration_s, 0.6 * stop_and_go);
  // The arm never comes to rest in between.
  for (size_t n = 1; n + 1 < traj.size(); ++n) ASSERT_GT(traj.qd[n].norm(), 1e-6) << "stops at sample " << n;
  // The smoothing stays near the polyline: a small fraction of the 0.03 rad step.
  EXPECT_LT(traj.max_deviation_rad, 0.01);
}

TEST(TrajectoryTimer, RandomPathsRespectLimits) {
  TrajectoryTimer::Config config;
  config.max_velocity_rad_s << 2.14, 1.5, 2.0, 3.0, 1.0, 2.14;
  config.max_acceleration_rad_s2 << 8.0, 5.0, 6.0, 12.0, 4.0, 8.0;
  auto timer = MakeTimer(config);
  std::mt19937 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<Vector6d> path;
    Vector6d q = Vector6d::Zero();
    q[2] = 1.0;
    for (int k = 0; k < 20 + 10 * trial; ++k) {
      path.push_back(q);
      for (int i = 0; i < 6; ++i) q[i] += 0.04 * n01(rng);
      if (k % 7 == 3) path.push_back(q);  // duplicates are merged
    }
    TimedTrajectory traj;
    const Status s = timer->Time(path, &traj);
    ASSERT_TRUE(s.ok()) << s.ToString();
    ExpectValid(traj, path, *timer);
  }
}

TEST(TrajectoryTimer, ReversalAndSingleWaypoint) {
  auto timer = MakeTimer();
  Vector6d a = Vector6d::Zero(), b = Vector6d::Zero();
  b[0] = 0.4;
  TimedTrajectory traj;
  ASSERT_TRUE(timer->Time({a, b, a}, &traj).ok());  // there and back: stops at the turn
  ExpectValid(traj, {a, b, a}, *timer);
  ASSERT_TRUE(timer->Time({b, b, b}, &traj).ok());
  EXPECT_EQ(traj.size(), 1u);
  EXPECT_EQ(traj.duration_s, 0.0);
  EXPECT_EQ(traj.q[0], b);
}

// Joint 3 runs down onto its lower limit (-0.061 rad) and then along it: the natural spline
// through those waypoints dips below the limit after the corner. The timer stops at the corner
// waypoint instead of refusing the path (the bench's seed-97 request 96 was refused like this),
// and the result stays inside the limits at every sample.
TEST(TrajectoryTimer, SplineOvershootAtAJointLimitStopsAtTheWaypoint) {
  auto timer = MakeTimer();
  const double low = timer->limits().lower_rad[2];
  std::vector<Vector6d> path;
  for (int k = 0; k < 8; ++k) {
    Vector6d q = Vector6d::Zero();
    q[0] = 0.08 * k;
    q[2] = k < 3 ? 0.5 - (0.5 - low) * k / 3.0 : low;
    q[2] = std::max(q[2], low);
    path.push_back(q);
  }
  TimedTrajectory traj;
  const Status s = timer->Time(path, &traj);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ExpectValid(traj, path, *timer);
  double min_q3 = 1e9;
  for (const Vector6d& q : traj.q) min_q3 = std::min(min_q3, q[2]);
  EXPECT_GE(min_q3, low - 1e-9);
  EXPECT_LE(min_q3, low + 1e-6);  // it does reach the limit (the waypoints are on it)
  // at rest on a sample at the corner waypoint, in motion elsewhere
  const double dt = 1.0 / timer->config().servo_rate_hz;
  const size_t n_corner = static_cast<size_t>(std::llround(traj.waypoint_t_s[3] / dt));
  ASSERT_LT(n_corner, traj.size() - 1);
  EXPECT_EQ(traj.qd[n_corner].cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LE((traj.q[n_corner] - path[3]).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(traj.qd[n_corner / 2].cwiseAbs().maxCoeff(), 0.1);
}

TEST(TrajectoryTimer, BadInputsAreErrors) {
  auto timer = MakeTimer();
  TimedTrajectory traj;
  EXPECT_EQ(timer->Time({}, &traj).code(), StatusCode::kInvalidArgument);
  Vector6d nan = Vector6d::Zero();
  nan[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(timer->Time({Vector6d::Zero(), nan}, &traj).code(), StatusCode::kInvalidArgument);
  Vector6d out_of_range = Vector6d::Zero();
  out_of_range[1] = 2.7;  // joint2 limit is 2.618
  EXPECT_EQ(timer->Time({Vector6d::Zero(), out_of_range}, &traj).code(), StatusCode::kOutOfRange);
  out_of_range = Vector6d::Zero();
  out_of_range[2] = -0.1;  // joint3 lower limit is -0.061
  EXPECT_EQ(timer->Time({out_of_range}, &traj).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(timer->Time({Vector6d::Zero()}, nullptr).code(), StatusCode::kInvalidArgument);

  std::unique_ptr<TrajectoryTimer> bad;
  TrajectoryTimer::Config config;
  config.max_velocity_rad_s[3] = 3.5;  // above the URDF 3.14 rad/s
  EXPECT_EQ(TrajectoryTimer::Create(config, &bad).code(), StatusCode::kInvalidArgument);
  config = TrajectoryTimer::Config();
  config.max_acceleration_rad_s2[0] = 0.0;
  EXPECT_EQ(TrajectoryTimer::Create(config, &bad).code(), StatusCode::kInvalidArgument);
  config = TrajectoryTimer::Config();
  config.servo_rate_hz = -1.0;
  EXPECT_EQ(TrajectoryTimer::Create(config, &bad).code(), StatusCode::kInvalidArgument);
  config = TrajectoryTimer::Config();
  config.urdf_path = "/nonexistent.urdf";
  EXPECT_FALSE(TrajectoryTimer::Create(config, &bad).ok());
}

TEST(TrajectoryTimer, LimitsComeFromTheUrdf) {
  JointLimits limits;
  ASSERT_TRUE(JointLimits::FromUrdf(PATHFORMER_DEFAULT_URDF, &limits).ok());
  EXPECT_NEAR(limits.upper_rad[1], 2.617993878, 1e-9);
  EXPECT_NEAR(limits.lower_rad[2], -0.061086524, 1e-9);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(limits.max_velocity_rad_s[i], 3.14159265, 1e-6);
  EXPECT_LE(TrajectoryTimer::Config().max_velocity_rad_s.maxCoeff(), limits.max_velocity_rad_s.minCoeff());
}

}  // namespace
}  // namespace pathformer
