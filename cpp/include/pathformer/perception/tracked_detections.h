// The tracker's reported objects as the runtime's Detections (io/messages.h): what the daemon's
// planner reads, whichever source filled it (its own perception or the twin's oracle).
// A detection's box is axis-aligned in the base frame (detection_t's convention), so a turned box
// reports the extents of its footprint's bounding rectangle; label "unknown" when the vote has
// none; confidence the track's. Occluded tracks are included at their last pose.
#pragma once

#include <cstdint>
#include <vector>

#include "pathformer/io/messages.h"
#include "pathformer/perception/object_catalogue.h"
#include "pathformer/perception/object_tracker.h"

namespace pathformer {

void TracksToDetections(const std::vector<Track>& tracks, const ObjectCatalogue& catalogue, std::int64_t utime,
                        Detections* out);

}  // namespace pathformer
