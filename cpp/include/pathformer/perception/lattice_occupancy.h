// From the octree to the lattice masks the planner consumes, all flat uint8 [sx * sy * sz] in
// lattice order (flat = (i * sy + j) * sz + k, see LatticeSpec), 1 = true:
//   occupied: an occupied octree leaf intersects the cell's cube (edge resolution_m, centred on
//             the cell), then filled down each column (ColumnFill): objects are solids standing
//             on the table (pathformer.scenes), whose inside and hidden faces are never seen;
//   blocked:  occupied inflated by the tool clearance (pathformer.workspace.inflate_obstacles):
//             blocked[x,y,z] = any occupied[x+dx, y+dy, z+dz], |dx|,|dy| <= xy, 0 <= dz <= up;
//   free:     omega & ~blocked.
// Cells below the lattice (z < z_min, the table and what is under it) are not represented, so the
// table is never an obstacle of a z >= 0 cell; OccupancyMap already keeps table returns out of
// the tree's hits. Unobserved cells that are not filled count as not occupied.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <octomap/OcTree.h>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"

namespace pathformer {

class OccupancyMap;

struct ToolClearance {
  int xy_cells = 1;  // lateral clearance, Chebyshev, cells
  int up_cells = 5;  // gripper body above the TCP, cells
};

// Fast inflation: an O(1)-per-cell upward pass along z (contiguous) then separable x and y
// dilations over contiguous slabs. `scratch` is resized to num_cells (reuse it between calls).
// occupied and blocked hold spec.num_cells() bytes each and must not alias.
void InflateClearance(const LatticeSpec& spec, const ToolClearance& clearance,
                      const std::uint8_t* occupied, std::uint8_t* blocked,
                      std::vector<std::uint8_t>* scratch);

// The definition, cell by cell (O(cells * neighbourhood)); the test reference for the fast pass.
void InflateClearanceReference(const LatticeSpec& spec, const ToolClearance& clearance,
                               const std::uint8_t* occupied, std::uint8_t* blocked);

class LatticeOccupancy {
 public:
  enum class ColumnFill {
    kNone,              // only cells that intersect an occupied leaf
    kBelowUnobserved,   // + unobserved cells below an occupied cell of their column
    // + every cell below an occupied cell of its column: the scene model of the training data
    // (prisms from the table up, containers = full-height walls + floor). Also covers an object
    // that arrived where the map still remembers free space (its hidden inside stays "free"
    // until seen again, which it never is). Conservative under overhangs (blocks below them).
    kBelowOccupied,
  };
  struct Config {
    ToolClearance clearance;
    ColumnFill column_fill = ColumnFill::kBelowOccupied;
  };

  // Omega starts all ones (every lattice cell reachable) until SetOmega.
  static Status Create(const LatticeSpec& spec, const Config& config,
                       std::unique_ptr<LatticeOccupancy>* out);

  // omega: spec.num_cells() bytes in flat order, nonzero = in the workspace.
  Status SetOmega(const std::vector<std::uint8_t>& omega);

  // Recomputes occupied / blocked / free from `tree`, whose map frame sits at T_base_map in the
  // base frame (a pure translation; anything else is rejected).
  Status Update(const octomap::OcTree& tree, const Eigen::Isometry3d& T_base_map);
  Status Update(const OccupancyMap& map);

  const LatticeSpec& spec() const { return spec_; }
  const Config& config() const { return config_; }
  const std::vector<std::uint8_t>& omega() const { return omega_; }
  const std::vector<std::uint8_t>& occupied() const { return occupied_; }
  const std::vector<std::uint8_t>& observed() const { return observed_; }
  const std::vector<std::uint8_t>& blocked() const { return blocked_; }
  const std::vector<std::uint8_t>& free() const { return free_; }

 private:
  LatticeOccupancy(const LatticeSpec& spec, const Config& config);
  void Rasterize(const octomap::OcTree& tree, const Eigen::Vector3d& map_origin_base_m);
  void FillBelowOccupied();

  LatticeSpec spec_;
  Config config_;
  std::vector<std::uint8_t> omega_, occupied_, observed_, blocked_, free_, scratch_;
};

}  // namespace pathformer
