#include "pathformer/perception/tracked_detections.h"

#include <cmath>

namespace pathformer {

void ReportedBoxes(const std::vector<Track>& tracks, const ObjectCatalogue& catalogue, std::vector<DetectionBox>* out) {
  out->clear();
  for (const Track& t : tracks) {
    if (!t.reported()) continue;
    DetectionBox d;
    d.label = t.class_index >= 0 && t.class_index < static_cast<int>(catalogue.classes.size())
                  ? catalogue.classes[t.class_index].label
                  : "unknown";
    if (t.color_index >= 0 && t.color_index < static_cast<int>(catalogue.colors.size())) {
      d.color = catalogue.colors[t.color_index].name;
    }
    d.position_m = t.geometry.centre_base_m;
    d.size_m = t.geometry.axis_aligned_size_m();
    d.confidence = t.confidence;
    d.track_id = t.id;
    d.state = t.state;
    out->push_back(d);
  }
}

}  // namespace pathformer
