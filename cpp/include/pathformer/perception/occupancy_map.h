// The probabilistic 3D map of the scene: an octomap::OcTree updated by ray casting from the
// camera, so that space seen through is cleared again (moving obstacles disappear), not only
// filled.
//
// Frames: the octree lives in a "map" frame that is the base frame translated by
// map_origin_base_m (T_base_map is a pure translation). Octree voxel k spans
// [k * res, (k + 1) * res) in the map frame; the default origin (-0.01, -0.01, -0.01) m puts the
// voxel boundaries of 20 mm and 10 mm trees on the lattice cell boundaries (cell c spans
// 0.02 c +- 0.01 m in the base frame), so voxels nest inside lattice cells instead of straddling
// two. Anything that reads tree() directly (collision checking via fcl::OcTree) must place it at
// T_base_map().
//
// Integration of one frame (each voxel gets at most one update per frame):
//   1. DepthToPoints back-projects the image (returns, and optional free rays at max range).
//   2. Returns below table_z_m + table_margin_m are table (or below-table) returns: the table is
//      not an obstacle, so they are rays whose end voxel is free, not a hit. All other returns
//      are hits.
//   3. With `discretize`, one ray is cast per distinct end voxel (to its centre) instead of one
//      per pixel (octomap's discretized insertion; the result differs only by sub-voxel ray
//      geometry and is much faster at 1 mm pixel footprints vs 20 mm voxels).
//   4. Voxels traversed by a ray are updated with prob_miss, hit voxels with prob_hit; a voxel
//      that is both in one frame counts as a hit.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <octomap/OcTree.h>

#include "pathformer/common/status.h"
#include "pathformer/perception/depth_frame.h"
#include "pathformer/perception/depth_to_points.h"
#include "pathformer/perception/ray_traversal.h"
#include "pathformer/perception/voxel_key_set.h"

namespace pathformer {

enum class VoxelState { kUnknown, kFree, kOccupied };

class OccupancyMap {
 public:
  struct Config {
    double resolution_m = 0.02;  // octree leaf edge; 0.01 nests 8 leaves per lattice cell
    Eigen::Vector3d map_origin_base_m{-0.01, -0.01, -0.01};
    // Depth handling (see DepthToPoints::Config).
    double min_range_m = 0.10;
    double max_range_m = 2.00;  // depth (z) beyond this is not a hit
    int stride = 1;
    bool free_rays_beyond_range = true;
    bool no_return_is_free = false;
    bool discretize = true;
    // Sensor model (probabilities, octomap's log-odds update). The clamping bounds set how fast
    // the map follows change, biased toward safety: a new obstacle shows in the first frame that
    // hits it (one hit outweighs a saturated free voxel, logit(0.7) > -logit(0.4)); an old one
    // needs ceil(logit(clamp_max) / -logit(prob_miss)) = 6 frames of misses (~0.2 s at 30 Hz).
    double prob_hit = 0.7;
    double prob_miss = 0.4;
    double clamping_thres_min = 0.4;
    double clamping_thres_max = 0.9;
    double occupancy_thres = 0.5;  // a voxel above this is occupied
    // The table plane (base frame z). Returns below table_z_m + table_margin_m are not hits.
    bool drop_table_returns = true;
    double table_z_m = 0.0;
    double table_margin_m = 0.005;  // must exceed the sensor noise on the table
  };

  struct IntegrationStats {
    int num_hits = 0;          // returns marked as obstacle surface
    int num_free_targets = 0;  // table returns + free rays
    int num_rays = 0;          // rays cast (after discretization)
    int num_free_updates = 0;  // distinct voxels updated as free
    int num_hit_updates = 0;   // distinct voxels updated as occupied
  };

  static Status ValidateConfig(const Config& config);
  // The back-projection settings of `config` (what Integrate reads each frame with).
  static DepthToPoints::Config DepthConfig(const Config& config);
  // The only way to build a map: rejects a bad config with a readable Status.
  static Status Create(const Config& config, std::unique_ptr<OccupancyMap>* out);

  // Integrates one frame. On error the map is unchanged.
  Status Integrate(const DepthFrame& frame);
  // Forgets everything (all voxels unknown).
  void Clear();

  VoxelState Query(const Eigen::Vector3d& p_base) const;

  const octomap::OcTree& tree() const { return *tree_; }
  // For consumers that keep the tree alive (fcl::OcTree takes a shared_ptr<const octomap::OcTree>).
  std::shared_ptr<const octomap::OcTree> shared_tree() const { return tree_; }
  Eigen::Isometry3d T_base_map() const;
  const Config& config() const { return config_; }
  const IntegrationStats& last_stats() const { return stats_; }

 private:
  explicit OccupancyMap(const Config& config);
  void CastRay(const octomap::point3d& origin_map, const octomap::point3d& end_map,
               bool end_is_free);

  Config config_;
  std::shared_ptr<octomap::OcTree> tree_;
  RayTraversal rays_;  // the tree's leaf grid: pixel keys and ray voxels (= octomap's)
  DepthToPoints depth_to_points_;
  IntegrationStats stats_;
  // Per-frame workspace, kept between frames.
  VoxelKeySet hit_keys_, free_target_keys_, free_keys_;
  VoxelKeySet hit_box_;  // hit_keys_ again, in the rays' key box (bitmap membership)
};

}  // namespace pathformer
