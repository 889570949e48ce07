#include "pathformer/perception/grasp_monitor.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

// A 45 mm cube on the table at (0.22, -0.20); the TCP closes 6 mm above its top (the daemon's
// final approach) and lifts. Frames every 50 ms.
constexpr double kTop = 0.045;
const Eigen::Vector3d kSpot(0.22, -0.20, kTop / 2);

Eigen::Isometry3d Tcp(double x, double y, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

GraspSighting Cube(int id, const Eigen::Vector3d& centre, double height = kTop, bool seen = true) {
  GraspSighting s;
  s.track_id = id;
  s.label = "cube";
  s.centre_m = centre;
  s.size_m = Eigen::Vector3d(0.045, 0.045, height);
  s.seen = seen;
  return s;
}

// The cube lifted by lift_m as the height grid reports it: its top rises, the box reaches down to
// the table (the camera cannot see under it).
GraspSighting Lifted(int id, double lift_m, double dx = 0.0) {
  const double top = kTop + lift_m;
  return Cube(id, Eigen::Vector3d(kSpot.x() + dx, kSpot.y(), top / 2), top);
}

struct Sequence {
  GraspMonitor m;
  std::int64_t t = 1'000'000;
  GraspVerdict Step(double tcp_z, const std::vector<GraspSighting>& s, double tcp_x = kSpot.x()) {
    t += 50'000;
    EXPECT_TRUE(m.Update(t, Tcp(tcp_x, kSpot.y(), tcp_z), s).ok());
    return m.verdict();
  }
};

constexpr double kClose = kTop + 0.006;

TEST(GraspMonitor, DefaultsAreValidAndBadConfigsAreRefused) {
  EXPECT_TRUE(GraspMonitor::ValidateConfig(GraspMonitor::Config{}).ok());
  GraspMonitor::Config c;
  c.spot_top_tol_m = 0.02;  // >= half the minimum lift: a held object could look left behind
  EXPECT_FALSE(GraspMonitor::ValidateConfig(c).ok());
  c = GraspMonitor::Config{};
  c.min_lift_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(GraspMonitor::ValidateConfig(c).ok());
  c = GraspMonitor::Config{};
  c.confirm_frames = 0;
  EXPECT_FALSE(GraspMonitor::ValidateConfig(c).ok());
}

TEST(GraspMonitor, ObjectThatComesUpWithTheGripperIsHeld) {
  Sequence r;
  ASSERT_TRUE(r.m.Closed(r.t, Tcp(kSpot.x(), kSpot.y(), kClose), {Cube(7, kSpot), Cube(8, {0.3, -0.08, 0.05})}).ok());
  EXPECT_EQ(r.m.object().track_id, 7);
  EXPECT_EQ(r.m.verdict(), GraspVerdict::kPending);
  // Below the minimum lift nothing is decided, whatever is seen.
  EXPECT_EQ(r.Step(kClose + 0.01, {Lifted(7, 0.01)}), GraspVerdict::kPending);
  EXPECT_EQ(r.Step(kClose + 0.04, {Lifted(7, 0.04)}), GraspVerdict::kPending);  // one frame: not yet
  EXPECT_EQ(r.Step(kClose + 0.04, {Lifted(7, 0.04)}), GraspVerdict::kHeld);
  EXPECT_TRUE(r.m.have_held_sighting());
  EXPECT_NE(r.m.why().find("came up"), std::string::npos) << r.m.why();
  // Carried away at transport height: still held.
  EXPECT_EQ(r.Step(0.20, {Cube(7, {0.30, -0.20, 0.16})}, 0.30), GraspVerdict::kHeld);
  r.m.Opened();
  EXPECT_EQ(r.m.verdict(), GraspVerdict::kIdle);
}

TEST(GraspMonitor, ObjectLeftStandingAtItsSpotIsMissed) {
  Sequence r;
  ASSERT_TRUE(r.m.Closed(r.t, Tcp(kSpot.x(), kSpot.y(), kClose), {Cube(7, kSpot)}).ok());
  EXPECT_EQ(r.Step(kClose + 0.04, {Cube(7, kSpot + Eigen::Vector3d(0.002, -0.001, 0.001))}), GraspVerdict::kPending);
  EXPECT_EQ(r.Step(kClose + 0.04, {Cube(7, kSpot)}), GraspVerdict::kMissed);
  EXPECT_NE(r.m.why().find("still standing"), std::string::npos) << r.m.why();
  // Terminal until the gripper opens: a later frame does not undo it.
  EXPECT_EQ(r.Step(kClose + 0.04, {Lifted(7, 0.04)}), GraspVerdict::kMissed);
}

TEST(GraspMonitor, ObjectSeenAwayFromTheGripperDuringTheCarryIsLost) {
  Sequence r;
  ASSERT_TRUE(r.m.Closed(r.t, Tcp(kSpot.x(), kSpot.y(), kClose), {Cube(7, kSpot), Cube(8, {0.3, 0.1, 0.05})}).ok());
  r.Step(kClose + 0.04, {Lifted(7, 0.04)});
  ASSERT_EQ(r.Step(kClose + 0.04, {Lifted(7, 0.04)}), GraspVerdict::kHeld);
  // Hidden during the carry (the arm is in the way): absence alone is no drop.
  for (int i = 0; i < 10; ++i) EXPECT_EQ(r.Step(0.20, {}, 0.26), GraspVerdict::kHeld);
  // Another cube of the scene, present at the close and far from the gripper: no drop.
  EXPECT_EQ(r.Step(0.20, {Cube(8, {0.3, 0.1, 0.05})}, 0.28), GraspVerdict::kHeld);
  // A new track of the held cube's footprint on the table below the gripper: dropped.
  const GraspSighting fallen = Cube(12, {0.31, -0.17, kTop / 2});
  EXPECT_EQ(r.Step(0.20, {fallen}, 0.30), GraspVerdict::kHeld);
  EXPECT_EQ(r.Step(0.20, {fallen}, 0.30), GraspVerdict::kLost);
  EXPECT_NE(r.m.why().find("dropped"), std::string::npos) << r.m.why();
}

TEST(GraspMonitor, HeldTrackFallingBelowTheFingersIsLost) {
  Sequence r;
  ASSERT_TRUE(r.m.Closed(r.t, Tcp(kSpot.x(), kSpot.y(), kClose), {Cube(7, kSpot)}).ok());
  r.Step(kClose + 0.05, {Lifted(7, 0.05)});
  ASSERT_EQ(r.Step(kClose + 0.05, {Lifted(7, 0.05)}), GraspVerdict::kHeld);
  // The same track a few centimetres behind the TCP at its height (the frame older than the joint
  // state): still with the gripper's band, not a drop.
  EXPECT_EQ(r.Step(0.20, {Cube(7, {0.25, -0.20, 0.17})}, 0.32), GraspVerdict::kHeld);
  EXPECT_EQ(r.Step(0.20, {Cube(7, {0.25, -0.20, 0.17})}, 0.32), GraspVerdict::kHeld);
  // Back on the table under the path: lost.
  r.Step(0.20, {Cube(7, {0.27, -0.20, kTop / 2})}, 0.30);
  EXPECT_EQ(r.Step(0.20, {Cube(7, {0.27, -0.20, kTop / 2})}, 0.30), GraspVerdict::kLost);
}

TEST(GraspMonitor, OccludedCameraGivesUnknownAfterTheWaitAndEvidenceStillDecides) {
  Sequence r;
  ASSERT_TRUE(r.m.Closed(r.t, Tcp(kSpot.x(), kSpot.y(), kClose), {Cube(7, kSpot)}).ok());
  // The track is occluded: its last pose (at the spot) is kept but is no evidence either way.
  const GraspSighting hidden = Cube(7, kSpot, kTop, /*seen=*/false);
  int frames = 0;
  while (r.Step(kClose + 0.04, {hidden}) == GraspVerdict::kPending && frames < 100) ++frames;
  EXPECT_EQ(r.m.verdict(), GraspVerdict::kUnknown);
  // decide_timeout_s = 1.5 s at 20 frames / s: about 30 frames, not one.
  EXPECT_GE(frames, 29);
  EXPECT_LE(frames, 32);
  // The view clears and the cube is seen still standing there: the lift failed after all.
  r.Step(kClose + 0.04, {Cube(7, kSpot)});
  EXPECT_EQ(r.Step(kClose + 0.04, {Cube(7, kSpot)}), GraspVerdict::kMissed);
}

TEST(GraspMonitor, AmbiguousFramesDecideNothing) {
  // One sighting with the gripper and one at the spot (a stacked twin, a split segment): the
  // camera cannot tell, and an alternation never reaches confirm_frames of one kind.
  Sequence r;
  ASSERT_TRUE(r.m.Closed(r.t, Tcp(kSpot.x(), kSpot.y(), kClose), {Cube(7, kSpot)}).ok());
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(r.Step(kClose + 0.04, {Lifted(7, 0.04), Cube(9, kSpot)}), GraspVerdict::kPending);
    EXPECT_EQ(r.Step(kClose + 0.04, i % 2 ? std::vector<GraspSighting>{Cube(7, kSpot)}
                                          : std::vector<GraspSighting>{Lifted(7, 0.04)}),
              GraspVerdict::kPending);
  }
}

TEST(GraspMonitor, NothingUnderTheTcpIsAMissWithAReason) {
  GraspMonitor m;
  const Status s = m.Closed(1, Tcp(0.0, 0.3, 0.1), {Cube(7, kSpot)});
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("nothing under the TCP"), std::string::npos) << s.message();
  EXPECT_EQ(m.verdict(), GraspVerdict::kMissed);
  // An object far below the fingers (the TCP 10 cm above the cube's top) is not under them either.
  EXPECT_EQ(m.Closed(2, Tcp(kSpot.x(), kSpot.y(), kTop + 0.10), {Cube(7, kSpot)}).code(), StatusCode::kNotFound);
}

TEST(GraspMonitor, BadInputIsAnErrorAndLosesNothing) {
  GraspMonitor m;
  Eigen::Isometry3d bad = Tcp(kSpot.x(), kSpot.y(), kClose);
  bad.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(m.Closed(1, bad, {Cube(7, kSpot)}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.verdict(), GraspVerdict::kIdle);  // not armed by a pose it cannot use
  // A NaN sighting next to the real one: reported, ignored, the grasp still judged.
  GraspSighting nan = Cube(3, kSpot);
  nan.centre_m.z() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(m.Closed(1'000'000, Tcp(kSpot.x(), kSpot.y(), kClose), {nan, Cube(7, kSpot)}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(m.object().track_id, 7);
  EXPECT_EQ(m.Update(1'050'000, Tcp(kSpot.x(), kSpot.y(), kClose + 0.04), {nan, Lifted(7, 0.04)}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_TRUE(m.Update(1'100'000, Tcp(kSpot.x(), kSpot.y(), kClose + 0.04), {Lifted(7, 0.04)}).ok());
  EXPECT_EQ(m.verdict(), GraspVerdict::kHeld);
  // A frame older than the last one, or a non-finite TCP: refused, the verdict kept.
  EXPECT_EQ(m.Update(1'000'000, Tcp(kSpot.x(), kSpot.y(), kClose), {Cube(7, kSpot)}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.Update(1'200'000, bad, {}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.verdict(), GraspVerdict::kHeld);
}

TEST(GraspMonitor, SightingsFromTracksKeepMatchedAndOccludedOnly) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  std::vector<Track> tracks(4);
  tracks[0].id = 1;
  tracks[0].state = TrackState::kConfirmed;
  tracks[0].last_seen_utime = 50;
  tracks[0].class_index = cat.FindClass("cube");
  tracks[0].geometry.size_m = Eigen::Vector3d(0.06, 0.02, 0.03);
  tracks[0].geometry.yaw_rad = M_PI / 2;
  tracks[1].id = 2;
  tracks[1].state = TrackState::kTentative;  // a young track of a moving object, matched now
  tracks[1].last_seen_utime = 50;
  tracks[2].id = 3;
  tracks[2].state = TrackState::kOccluded;
  tracks[2].last_seen_utime = 10;
  tracks[3].id = 4;
  tracks[3].state = TrackState::kTentative;  // not matched in this frame
  tracks[3].last_seen_utime = 40;
  std::vector<GraspSighting> s;
  GraspSightings(tracks, cat, 50, &s);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].label, "cube");
  EXPECT_NEAR(s[0].size_m.x(), 0.02, 1e-9);  // turned: the footprint's extents along base x, y
  EXPECT_TRUE(s[0].seen && s[1].seen);
  EXPECT_FALSE(s[2].seen);
  EXPECT_EQ(s[2].track_id, 3);
}

}  // namespace
}  // namespace pathformer
