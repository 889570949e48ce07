#include "pathformer/perception/object_tracker.h"

#include <gtest/gtest.h>

namespace pathformer {
namespace {

FrameObject Det(double x, double y, int label, double conf = 0.8, int color = 0) {
  FrameObject d;
  d.geometry.centre_base_m = Eigen::Vector3d(x, y, 0.05);
  d.geometry.size_m = Eigen::Vector3d(0.08, 0.08, 0.1);
  d.label.class_index = label;
  d.label.confidence = conf;
  d.label.color.index = color;
  d.label.color.confidence = 0.9;
  return d;
}

auto kVisible = [](const Eigen::Vector3d&) { return Visibility::kVisible; };
auto kHidden = [](const Eigen::Vector3d&) { return Visibility::kOccluded; };

int Reported(const ObjectTracker& t) {
  int n = 0;
  for (const Track& tr : t.tracks()) n += tr.reported();
  return n;
}

TEST(ObjectTracker, ReportsOnlyObjectsSeenConsistently) {
  ObjectTracker t(4, 3);
  std::int64_t utime = 0;
  t.Update({Det(0.2, 0.1, 1)}, utime += 100000, kVisible);
  EXPECT_EQ(Reported(t), 0) << "one sighting is not enough";
  t.Update({Det(0.201, 0.1, 1)}, utime += 100000, kVisible);
  EXPECT_EQ(Reported(t), 0);
  t.Update({Det(0.2, 0.101, 1)}, utime += 100000, kVisible);
  ASSERT_EQ(Reported(t), 1);
  EXPECT_EQ(t.tracks()[0].class_index, 1);
  // A one-frame flicker elsewhere never gets reported and is dropped.
  t.Update({Det(0.2, 0.1, 1), Det(-0.2, 0.3, 2)}, utime += 100000, kVisible);
  EXPECT_EQ(Reported(t), 1);
  t.Update({Det(0.2, 0.1, 1)}, utime += 100000, kVisible);
  t.Update({Det(0.2, 0.1, 1)}, utime += 100000, kVisible);
  EXPECT_EQ(t.tracks().size(), 1u);
}

TEST(ObjectTracker, LabelIsTheFrameMajorityAndLowConfidenceIsGated) {
  ObjectTracker t(4, 3);
  std::int64_t utime = 0;
  for (int label : {2, 3, 2, 2, 3, 2}) t.Update({Det(0.2, 0.1, label)}, utime += 100000, kVisible);
  ASSERT_EQ(t.tracks().size(), 1u);
  EXPECT_EQ(t.tracks()[0].class_index, 2);
  EXPECT_NEAR(t.tracks()[0].confidence, 4.0 / 6.0 * 0.8, 1e-9);
  ObjectTracker unsure(4, 3);
  for (int k = 0; k < 6; ++k) unsure.Update({Det(0.2, 0.1, 1, 0.1)}, utime += 100000, kVisible);
  EXPECT_EQ(Reported(unsure), 0) << "consistent but never confident";
}

TEST(ObjectTracker, OccludedKeepsTheLastPoseAndVisibleMissesLoseIt) {
  ObjectTracker::Config c;
  c.occluded_keep_s = 1.0;
  ObjectTracker t(4, 3, c);
  std::int64_t utime = 0;
  for (int k = 0; k < 4; ++k) t.Update({Det(0.2, 0.1, 1), Det(-0.1, 0.3, 0)}, utime += 100000, kVisible);
  ASSERT_EQ(Reported(t), 2);
  const int id = t.tracks()[0].id;
  // Hidden for 0.5 s: occluded, still reported at its last pose.
  for (int k = 0; k < 5; ++k) t.Update({Det(-0.1, 0.3, 0)}, utime += 100000, kHidden);
  ASSERT_EQ(t.tracks()[0].id, id);
  EXPECT_EQ(t.tracks()[0].state, TrackState::kOccluded);
  EXPECT_TRUE(t.tracks()[0].reported());
  EXPECT_NEAR(t.tracks()[0].geometry.centre_base_m.x(), 0.2, 1e-9);
  // Seen again: the same track.
  t.Update({Det(0.2, 0.1, 1), Det(-0.1, 0.3, 0)}, utime += 100000, kVisible);
  EXPECT_EQ(t.tracks()[0].id, id);
  EXPECT_EQ(t.tracks()[0].state, TrackState::kConfirmed);
  // Hidden beyond occluded_keep_s: lost, then dropped after lost_keep_s.
  for (int k = 0; k < 12; ++k) t.Update({Det(-0.1, 0.3, 0)}, utime += 100000, kHidden);
  EXPECT_EQ(t.tracks()[0].state, TrackState::kLost);
  EXPECT_FALSE(t.tracks()[0].reported());
  for (int k = 0; k < 25; ++k) t.Update({Det(-0.1, 0.3, 0)}, utime += 100000, kHidden);
  ASSERT_EQ(t.tracks().size(), 1u);
  // The spot in plain view but empty: lost after lost_after_misses frames.
  for (int k = 0; k < 3; ++k) t.Update({}, utime += 100000, kVisible);
  EXPECT_EQ(t.tracks()[0].state, TrackState::kLost);
  // A new object gets a new id.
  for (int k = 0; k < 3; ++k) t.Update({Det(0.2, 0.1, 1)}, utime += 100000, kVisible);
  for (const Track& tr : t.tracks()) EXPECT_NE(tr.id, id);
}

TEST(ObjectTracker, FollowsAMovingObjectWithinTheGate) {
  ObjectTracker t(4, 3);
  std::int64_t utime = 0;
  for (int k = 0; k < 10; ++k) t.Update({Det(0.2 + 0.03 * k, 0.1, 1)}, utime += 100000, kVisible);
  ASSERT_EQ(t.tracks().size(), 1u);
  EXPECT_GT(t.tracks()[0].geometry.centre_base_m.x(), 0.4);
  t.Update({Det(0.9, 0.1, 1)}, utime += 100000, kVisible);  // a jump beyond the gate: a new track
  EXPECT_EQ(t.tracks().size(), 2u);
}

// A phone half hidden (D3 frames): some frames complete its seen part under the hidden half, some
// cannot tell which way it goes. The same part seen again must not move it (the daemon re-plans on
// every 2 cm move of its target); the part pushed or lifted must.
TEST(ObjectTracker, TheSamePartSeenAgainLeavesThePose) {
  ObjectTracker t(4, 3);
  std::int64_t utime = 0;
  auto phone = [](double y, double len, bool open) {
    FrameObject d = Det(-0.265, y, 1, 0.9);
    d.geometry.size_m = Eigen::Vector3d(len, 0.075, 0.012);
    d.geometry.yaw_rad = -1.5707963267948966;  // size_m.x() along base y
    d.geometry.open_sides = open ? ObjectGeometry::kOpenLongMinus : 0;
    d.geometry.rect_centre_m = Eigen::Vector2d(-0.265, -0.202);  // what the camera sees of it
    d.geometry.rect_size_m = Eigen::Vector2d(0.075, 0.070);
    d.geometry.rect_yaw_rad = 0.0;
    return d;
  };
  for (int k = 0; k < 3; ++k) t.Update({phone(-0.237, 0.140, true)}, utime += 100000, kVisible);
  ASSERT_EQ(Reported(t), 1);
  const Eigen::Vector3d pose = t.tracks()[0].geometry.centre_base_m;
  t.Update({phone(-0.202, 0.070, true)}, utime += 100000, kVisible);  // the part alone, not completed
  EXPECT_LT((t.tracks()[0].geometry.centre_base_m - pose).norm(), 1e-9);
  EXPECT_EQ(t.tracks()[0].hits, 4) << "still a sighting";
  // The part itself pushed 4 cm: the pose follows.
  FrameObject pushed = phone(-0.277, 0.140, true);
  pushed.geometry.rect_centre_m.y() -= 0.04;
  t.Update({pushed}, utime += 100000, kVisible);
  EXPECT_NEAR(t.tracks()[0].geometry.centre_base_m.y(), -0.277, 1e-9);
  // Lifted (the top 3 cm higher): the pose follows.
  FrameObject lifted = pushed;
  lifted.geometry.size_m.z() += 0.03;
  lifted.geometry.centre_base_m.z() += 0.03;
  t.Update({lifted}, utime += 100000, kVisible);
  EXPECT_NEAR(t.tracks()[0].geometry.centre_base_m.z(), lifted.geometry.centre_base_m.z(), 1e-9);
  // Seen whole, 2 cm on: the pose follows.
  t.Update({phone(-0.257, 0.140, false)}, utime += 100000, kVisible);
  EXPECT_NEAR(t.tracks()[0].geometry.centre_base_m.y(), -0.257, 1e-9);
}

}  // namespace
}  // namespace pathformer
