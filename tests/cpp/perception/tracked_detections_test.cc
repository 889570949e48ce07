#include "pathformer/perception/tracked_detections.h"

#include <cmath>

#include <gtest/gtest.h>

#include "pathformer/tasks/task_builder.h"

namespace pathformer {
namespace {

TEST(TrackedDetections, WhatIsReportedIsWhatThePlannerMayUse) {
  // A track is reported only at the planner's confidence floor: never seen but ungroundable.
  EXPECT_EQ(ObjectTracker::Config().min_confidence, TaskBuilderConfig().min_confidence);
  EXPECT_EQ(TaskBuilderConfig().min_confidence, GroundingConfig().min_confidence);
}

TEST(TrackedDetections, ReportedTracksBecomeAxisAlignedBoxes) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  std::vector<Track> tracks(3);
  tracks[0].id = 4;
  tracks[0].state = TrackState::kConfirmed;
  tracks[0].class_index = cat.FindClass("book");
  tracks[0].color_index = cat.FindColor("red");
  tracks[0].confidence = 0.9;
  tracks[0].geometry.centre_base_m = Eigen::Vector3d(0.3, -0.1, 0.015);
  tracks[0].geometry.size_m = Eigen::Vector3d(0.2, 0.1, 0.03);
  tracks[0].geometry.yaw_rad = M_PI / 2;  // long side along base y
  tracks[1].state = TrackState::kTentative;  // not reported
  tracks[2].state = TrackState::kOccluded;   // reported at its last pose
  tracks[2].class_index = -1;
  std::vector<DetectionBox> d;
  ReportedBoxes(tracks, cat, &d);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].label, "book");
  EXPECT_EQ(d[0].color, "red");
  EXPECT_EQ(d[0].track_id, 4);
  EXPECT_NEAR(d[0].size_m.x(), 0.1, 1e-9);
  EXPECT_NEAR(d[0].size_m.y(), 0.2, 1e-9);
  EXPECT_DOUBLE_EQ(d[0].confidence, 0.9);
  EXPECT_EQ(d[1].label, "unknown");
  EXPECT_EQ(d[1].color, "");
  EXPECT_EQ(d[1].state, TrackState::kOccluded);
}

}  // namespace
}  // namespace pathformer
