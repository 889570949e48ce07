#include "pathformer/trajectory/tracking_monitor.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

using V6 = TrackingMonitor::Vector6d;

std::unique_ptr<TrackingMonitor> Make(TrackingMonitor::Config c = {}) {
  std::unique_ptr<TrackingMonitor> m;
  const Status s = TrackingMonitor::Create(c, &m);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return m;
}

// A ramp of joint `j` at speed v rad/s from 0, set-points at 100 Hz.
V6 Ramp(int j, double v, double t) {
  V6 q = V6::Zero();
  q[j] = v * std::max(t, 0.0);
  return q;
}

TEST(TrackingMonitor, ALagInsideTheGraceIsOnTrackAtAnySpeed) {
  auto m = Make();  // grace 0.2 s
  for (int k = 0; k <= 200; ++k) {
    const double t = k * 0.01;
    m->Command(t, Ramp(1, 3.0, t));
    // The arm shows the set-point of 150 ms ago (3 rad/s: 0.45 rad behind the newest).
    const auto r = m->Check(t, Ramp(1, 3.0, t - 0.15));
    ASSERT_TRUE(r.ok) << "t=" << t << " error " << r.error_rad;
    EXPECT_EQ(r.error_rad, 0.0);
    if (k > 20) EXPECT_NEAR(r.lead_rad, 0.45, 1e-9);
  }
}

TEST(TrackingMonitor, AStalledJointTripsWhenItsSetPointsLeaveTheWindow) {
  auto m = Make();  // max error 0.3 rad, grace 0.2 s
  double trip_t = -1.0;
  TrackingMonitor::Report trip;
  for (int k = 0; k <= 200 && trip_t < 0; ++k) {
    const double t = k * 0.01;
    V6 q = Ramp(2, 1.0, t);
    q[0] = 0.5 * t;            // another joint that tracks perfectly
    m->Command(t, q);
    V6 meas = V6::Zero();      // joint 2 stalled at its start
    meas[0] = 0.5 * std::max(t - 0.05, 0.0);
    const auto r = m->Check(t, meas);
    if (!r.ok) {
      trip_t = t;
      trip = r;
    }
  }
  // error = (t - grace - one period) x 1 rad/s: beyond 0.3 rad from t ~ 0.51 s on.
  ASSERT_GT(trip_t, 0.0);
  EXPECT_NEAR(trip_t, 0.515, 0.011);
  EXPECT_EQ(trip.joint, 2);
  EXPECT_GT(trip.error_rad, 0.3);
  EXPECT_LT(trip.error_rad, 0.32);
  EXPECT_NEAR(trip.lead_rad, trip_t, 1e-9);
}

TEST(TrackingMonitor, ADraggedJointTripsLaterThanAStalledOne) {
  auto m = Make();
  double trip_t = -1.0;
  for (int k = 0; k <= 400 && trip_t < 0; ++k) {
    const double t = k * 0.01;
    m->Command(t, Ramp(4, 1.0, t));
    if (!m->Check(t, Ramp(4, 0.5, t)).ok) trip_t = t;  // at half the commanded speed
  }
  // error = 0.5 t - (the set-point in effect 0.2 s ago, 0.21 s at 100 Hz) > 0.3 from t ~ 1.02 s.
  EXPECT_NEAR(trip_t, 1.025, 0.011);
}

TEST(TrackingMonitor, HoldingStillNearTheSetPointIsOnTrack) {
  auto m = Make();
  V6 q;
  q << 0.1, -0.2, 0.3, 0.0, 1.0, -1.0;
  for (int k = 0; k < 100; ++k) {
    m->Command(k * 0.01, q);
    V6 meas = q;
    meas[3] += (k % 2 ? 1e-3 : -1e-3);
    const auto r = m->Check(k * 0.01 + 0.005, meas);
    EXPECT_TRUE(r.ok);
    EXPECT_NEAR(r.error_rad, 1e-3, 1e-12);
    EXPECT_EQ(r.joint, 3);
  }
  V6 off = q;
  off[5] += 0.31;
  const auto r = m->Check(1.0, off);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.joint, 5);
  EXPECT_NEAR(r.error_rad, 0.31, 1e-12);
}

TEST(TrackingMonitor, SetPointsPublishedAfterTheStateAreNotCompared) {
  auto m = Make();
  EXPECT_TRUE(m->Check(0.0, V6::Zero()).ok);     // nothing commanded yet
  EXPECT_EQ(m->Check(0.0, V6::Zero()).joint, -1);
  m->Command(1.0, V6::Constant(2.0));
  const auto r = m->Check(0.99, V6::Zero());       // received before that command
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.joint, -1);
  EXPECT_FALSE(m->Check(1.5, V6::Zero()).ok);
  m->Reset();
  EXPECT_TRUE(m->Check(1.5, V6::Zero()).ok);
}

TEST(TrackingMonitor, TheWindowRingWrapsWithoutLosingTheCheck) {
  TrackingMonitor::Config c;
  c.grace_s = 0.05;
  c.max_command_hz = 100.0;  // capacity 7
  auto m = Make(c);
  EXPECT_GE(m->capacity(), 7u);  // ceil(0.05 x 100) + 2
  EXPECT_LE(m->capacity(), 8u);
  for (int k = 0; k < 1000; ++k) m->Command(k * 0.01, Ramp(0, 1.0, k * 0.01));
  EXPECT_TRUE(m->Check(9.99, Ramp(0, 1.0, 9.95)).ok);
  EXPECT_EQ(m->Check(9.99, Ramp(0, 1.0, 9.95)).error_rad, 0.0);
  const auto r = m->Check(9.99, Ramp(0, 1.0, 9.5));
  EXPECT_FALSE(r.ok);
  EXPECT_NEAR(r.error_rad, 9.935 - 9.5, 0.006);  // from the set-point that opened the window
}

TEST(TrackingMonitor, ANonFiniteStateIsNotOnTrack) {
  auto m = Make();
  m->Command(0.0, V6::Zero());
  V6 q = V6::Zero();
  q[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(m->Check(0.1, q).ok);
}

TEST(TrackingMonitor, PaceFallsWithTheLeadAtABoundedRateAndRecovers) {
  auto m = Make();  // pace_lead 0.12, min 0.25, 4 /s
  EXPECT_EQ(m->Pace(V6::Zero(), 0.01), 1.0);     // no set-point yet
  m->Command(0.0, V6::Constant(0.1));
  EXPECT_EQ(m->Pace(V6::Zero(), 0.01), 1.0);     // lead 0.1 < 0.12
  V6 far = V6::Zero();
  far[2] = 0.3;                                  // lead 0.3 > 2 x 0.12: target min_pace
  m->Command(0.01, far);
  double p = m->Pace(V6::Zero(), 0.01);
  EXPECT_NEAR(p, 0.96, 1e-12);                   // slewed: 4 /s x 10 ms
  for (int k = 0; k < 100; ++k) p = m->Pace(V6::Zero(), 0.01);
  EXPECT_NEAR(p, 0.25, 1e-12);
  V6 mid = far;
  mid[2] = 0.3 - 0.18;                           // lead 0.18: halfway down the ramp
  for (int k = 0; k < 100; ++k) p = m->Pace(mid, 0.01);
  EXPECT_NEAR(p, 1.0 - 0.5 * 0.75, 1e-9);
  for (int k = 0; k < 100; ++k) p = m->Pace(far, 0.01);
  EXPECT_NEAR(p, 1.0, 1e-12);                    // at the set-point again
  m->Reset();
  EXPECT_EQ(m->Pace(V6::Zero(), 0.01), 1.0);
}

TEST(TrackingMonitor, PaceOffNeverSlows) {
  TrackingMonitor::Config c;
  c.pace_lead_rad = 0.0;
  auto m = Make(c);
  m->Command(0.0, V6::Constant(3.0));
  EXPECT_EQ(m->Pace(V6::Zero(), 0.01), 1.0);
}

TEST(TrackingMonitor, CreateRefusesBadConfigs) {
  std::unique_ptr<TrackingMonitor> m;
  auto bad = [&](auto edit) {
    TrackingMonitor::Config c;
    edit(c);
    return !TrackingMonitor::Create(c, &m).ok();
  };
  EXPECT_TRUE(bad([](auto& c) { c.max_error_rad = 0.0; }));
  EXPECT_TRUE(bad([](auto& c) { c.max_error_rad = std::numeric_limits<double>::quiet_NaN(); }));
  EXPECT_TRUE(bad([](auto& c) { c.grace_s = -0.1; }));
  EXPECT_TRUE(bad([](auto& c) { c.grace_s = 10.0; }));
  EXPECT_TRUE(bad([](auto& c) { c.max_command_hz = 0.0; }));
  EXPECT_TRUE(bad([](auto& c) { c.pace_lead_rad = -1.0; }));
  EXPECT_TRUE(bad([](auto& c) { c.min_pace = 0.0; }));
  EXPECT_TRUE(bad([](auto& c) { c.max_pace_rate_per_s = 0.0; }));
  EXPECT_TRUE(TrackingMonitor::Create(TrackingMonitor::Config{}, &m).ok());
}

}  // namespace
}  // namespace pathformer
