// The table plane from 3D points: RANSAC over a bounded sample, then a least-squares refit on the
// inliers. The plane is expected roughly horizontal in the base frame (z = 0 is the nominal table):
// candidates tilted more than max_tilt_deg from base z are rejected, so a large box side or a wall
// cannot win. The fit reports its residual so a caller can tell a good table from a poor one.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "pathformer/common/status.h"

namespace pathformer {

struct TablePlane {
  Eigen::Vector3d normal_base = Eigen::Vector3d::UnitZ();  // unit, pointing up (+z side)
  double offset_m = 0.0;   // plane: normal . p + offset = 0; height(p) = normal . p + offset
  double rms_residual_m = 0.0;  // of the inliers, after the refit
  int num_inliers = 0;
  int num_points = 0;      // points the fit looked at (after subsampling)
  double tilt_deg = 0.0;   // angle between normal and base z

  double HeightOf(const Eigen::Vector3f& p) const {
    return normal_base.x() * p.x() + normal_base.y() * p.y() + normal_base.z() * p.z() + offset_m;
  }
};

class TablePlaneFitter {
 public:
  struct Config {
    int iterations = 80;            // RANSAC hypotheses
    int max_points = 4000;          // points sampled from the input (evenly) for RANSAC and refit
    double inlier_threshold_m = 0.006;
    double max_tilt_deg = 15.0;     // vs base z
    double min_inlier_fraction = 0.2;  // of the sampled points, else "no table"
    int min_points = 50;
    std::uint32_t seed = 1;         // hypotheses are deterministic per config
  };

  TablePlaneFitter() : TablePlaneFitter(Config{}) {}
  explicit TablePlaneFitter(const Config& config);

  static Status ValidateConfig(const Config& config);

  // Fits the plane to base-frame points (NaN / inf points are skipped). kNotFound when too few
  // points or no horizontal plane holds min_inlier_fraction of them.
  Status Fit(const std::vector<Eigen::Vector3f>& points_base, TablePlane* out);

 private:
  Config config_;
  std::vector<Eigen::Vector3f> sample_;  // reused across frames
};

}  // namespace pathformer
