// The tracker's reported objects as detection boxes, the form the runtime's planner reads
// (detection_t's convention), whichever source filled it (its own perception or an oracle).
// A box is axis-aligned in the base frame, so a turned box reports the extents of its footprint's
// bounding rectangle; label "unknown" when the vote has none; confidence the track's. Occluded
// tracks are included at their last pose (state says so).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "pathformer/perception/object_catalogue.h"
#include "pathformer/perception/object_tracker.h"

namespace pathformer {

struct DetectionBox {
  std::string label;
  std::string color;  // "" when none was seen
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // box centre, base frame
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();      // full extents along base x, y, z
  double confidence = 0.0;
  int track_id = 0;
  TrackState state = TrackState::kConfirmed;
};

void ReportedBoxes(const std::vector<Track>& tracks, const ObjectCatalogue& catalogue, std::vector<DetectionBox>* out);

}  // namespace pathformer
