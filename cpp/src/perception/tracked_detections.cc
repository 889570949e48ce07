#include "pathformer/perception/tracked_detections.h"

#include <cmath>

namespace pathformer {

void TracksToDetections(const std::vector<Track>& tracks, const ObjectCatalogue& catalogue, std::int64_t utime,
                        Detections* out) {
  out->utime = utime;
  out->detections.clear();
  for (const Track& t : tracks) {
    if (!t.reported()) continue;
    Detection d;
    d.label = t.class_index >= 0 && t.class_index < static_cast<int>(catalogue.classes.size())
                  ? catalogue.classes[t.class_index].label
                  : "unknown";
    d.position_m = t.geometry.centre_base_m;
    const double c = std::abs(std::cos(t.geometry.yaw_rad)), s = std::abs(std::sin(t.geometry.yaw_rad));
    const double l = t.geometry.size_m.x(), w = t.geometry.size_m.y();
    d.size_m = Eigen::Vector3d(c * l + s * w, s * l + c * w, t.geometry.size_m.z());
    d.confidence = static_cast<float>(t.confidence);
    out->detections.push_back(d);
  }
}

}  // namespace pathformer
