#include "pathformer/perception/tracked_detections.h"

#include <gtest/gtest.h>

namespace pathformer {
namespace {

TEST(TrackedDetections, ReportedTracksBecomeAxisAlignedDetections) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  std::vector<Track> tracks(3);
  tracks[0].state = TrackState::kConfirmed;
  tracks[0].class_index = cat.FindClass("book");
  tracks[0].confidence = 0.9;
  tracks[0].geometry.centre_base_m = Eigen::Vector3d(0.3, -0.1, 0.015);
  tracks[0].geometry.size_m = Eigen::Vector3d(0.2, 0.1, 0.03);
  tracks[0].geometry.yaw_rad = M_PI / 2;  // long side along base y
  tracks[1].state = TrackState::kTentative;  // not reported
  tracks[2].state = TrackState::kOccluded;   // reported at its last pose
  tracks[2].class_index = -1;
  Detections d;
  TracksToDetections(tracks, cat, 77, &d);
  EXPECT_EQ(d.utime, 77);
  ASSERT_EQ(d.detections.size(), 2u);
  EXPECT_EQ(d.detections[0].label, "book");
  EXPECT_NEAR(d.detections[0].size_m.x(), 0.1, 1e-9);
  EXPECT_NEAR(d.detections[0].size_m.y(), 0.2, 1e-9);
  EXPECT_FLOAT_EQ(d.detections[0].confidence, 0.9f);
  EXPECT_EQ(d.detections[1].label, "unknown");
  EXPECT_TRUE(Validate(d).ok());
}

}  // namespace
}  // namespace pathformer
