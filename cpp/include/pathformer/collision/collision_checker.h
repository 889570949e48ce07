// Collision checking of arm configurations and joint-space paths against the table plane, an
// OctoMap occupancy tree, extra boxes and the arm itself, with FCL 0.7 (double precision).
//
// Arm geometry = the URDF <collision> primitives (cylinders/boxes), placed by LinkKinematics.
// Conventions: everything is in the robot base frame (z = 0 the table plane unless
// table_height_m says otherwise); q in radians, ordered joint1..joint6.
// Not thread-safe: InCollision/CheckPath reuse a preallocated workspace (one checker per thread).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/collision/link_kinematics.h"
#include "pathformer/common/status.h"

namespace octomap {
class OcTree;
}
namespace fcl {
template <typename S>
class CollisionObject;
template <typename S>
struct CollisionRequest;
template <typename S>
struct CollisionResult;
}  // namespace fcl

namespace pathformer {

struct CollisionReport {
  enum class Kind { kNone, kTable, kOctree, kBox, kSelf, kInvalidInput };
  bool in_collision = false;
  Kind kind = Kind::kNone;
  std::string link;   // arm link that hit something
  std::string other;  // "table", "octree", the box name, or the other link (self collision)
  bool has_point = false;
  Eigen::Vector3d point_base_m = Eigen::Vector3d::Zero();  // a contact point, when FCL gives one
  std::string ToString() const;
};

struct PathReport {
  bool collision_free = true;
  int num_configurations_checked = 0;
  // First colliding configuration: on segment k (waypoint k -> k+1) at fraction in [0, 1];
  // k = 0, fraction 0 means the first waypoint itself. -1 when collision free.
  int segment_index = -1;
  double segment_fraction = 0.0;
  Vector6d q_collision = Vector6d::Zero();
  CollisionReport collision;
};

class CollisionChecker {
 public:
  struct Config {
    // URDF to load in Create(config, out); empty = PATHFORMER_DEFAULT_URDF (models/robots/lite6.urdf).
    std::string urdf_path;
    // Static links (no movable joint between them and the root: link_base) are never checked
    // against the table, octree or boxes: no plan can move them, and what the map shows there is
    // the table top or the robot itself. They still count for self collision.
    //
    // Table: the half-space z < table_height_m + table_margin_m is forbidden to every other
    // checked link except table_exempt_links. Evaluated exactly from the primitives' lowest
    // points; padding_m does not apply here (the margin is the table's own padding).
    double table_height_m = 0.0;
    double table_margin_m = 0.005;
    std::vector<std::string> table_exempt_links;
    // Inflation of every link primitive (radius / half extents) against the octree and boxes,
    // covering map noise and the deviation of the timed trajectory from the checked polyline.
    double padding_m = 0.01;
    // CheckPath interpolates each segment linearly in joint space so that no joint moves more
    // than this between two checked configurations. At 0.6 m reach, 0.02 rad ~ 12 mm of travel.
    double max_joint_step_rad = 0.02;
    // Links considered at all; empty = every link that has collision geometry.
    std::vector<std::string> check_links;
    // Links exempt from the octree and boxes (e.g. the gripper touching a grasped object);
    // they still count for the table and self collision.
    std::vector<std::string> ignore_links;
    // Self collision between link pairs at least min_joint_distance_self joints apart on the
    // kinematic tree (2 = skip only directly adjacent links). The URDF primitives are
    // conservative and overlap in ordinary poses for close pairs: link4/link6 and link3/link5 at
    // any wrist bend, link_base/link2 as soon as the upper arm dips below horizontal (that is the
    // shoulder housing, not a collision), hence 3. For the same reason link3 (its forearm
    // cylinder reaches the wrist centre) overlaps link6 and the gripper box whenever joint5 bends
    // past ~75 deg, which tool-down poses at high z need: listed in self_disabled_pairs. Pairs
    // touching at the home configuration q = 0 are disabled too. With these defaults every Omega
    // cell's IK pose is free of self collision (tested against the Python IK).
    bool check_self_collision = true;
    int min_joint_distance_self = 3;
    std::vector<std::pair<std::string, std::string>> self_disabled_pairs{{"link3", "link6"},
                                                                      {"link3", "gripper"}};
    bool disable_self_pairs_touching_at_home = true;
    double self_padding_m = 0.0;
    // Broad phase against the octree: a summed-volume table of its occupied leaves (built in
    // SetEnvironment) answers "is any occupied voxel inside this shape's padded AABB?" in O(1);
    // only shapes whose box holds one go to FCL's octree traversal. Exact (the same verdicts as
    // without it: an AABB contains its shape; tested against the plain FCL path).
    bool octree_broad_phase = true;
    // Second stage of the broad phase: a shape whose AABB holds an occupied voxel is cut into 4
    // slices along its long axis, and goes to FCL only when one slice's AABB does too (a tilted
    // forearm's AABB is mostly empty space). Exact as well (tested against FCL alone); the
    // benchmark times path checks with and without it side by side (README, performance).
    bool octree_slices = true;
    // ClearanceAt (the bounded segment check): octree clearance is bounded by a doubling ladder
    // clearance_step_m .. 32 x clearance_step_m of inflated broad-phase slices, and below the
    // first level by the distance of the shape's enclosing capsule to each occupied voxel near
    // it; self pairs by the larger of their AABB gap and their capsules' distance, boxes by the
    // AABB gap, both with FCL's distance where that bound is below clearance_exact_below_m. Every distance is lowered by
    // clearance_margin_m before it is used as a bound.
    double clearance_step_m = 0.0025;
    double clearance_exact_below_m = 0.01;
    double clearance_margin_m = 1e-4;
  };

  // Lower bounds (m) on the distance from each checked shape to what it must not touch, at one
  // configuration (ClearanceAt). Never too large; may be too small.
  struct Clearance {
    // Per shape (shape_links() order): to the boxes and octree (the padded shape), and to the
    // table plane + margin (its lowest point); +inf where nothing applies.
    std::vector<double> env_m, table_m;
    std::vector<CollisionReport::Kind> env_kind;     // which gave env_m (box or octree)
    std::vector<double> self_pair_m;                 // per self pair (self_pair_shapes() order)
  };

  // Loads config.urdf_path (or the default URDF) and builds the checker.
  static Status Create(const Config& config, std::unique_ptr<CollisionChecker>* out);
  static Status Create(const LinkKinematics& kinematics, const Config& config,
                       std::unique_ptr<CollisionChecker>* out);
  ~CollisionChecker();
  CollisionChecker(const CollisionChecker&) = delete;
  CollisionChecker& operator=(const CollisionChecker&) = delete;

  // Replaces the occupancy tree (null or empty = no octree obstacles). The tree's frame is
  // T_base_map in the base frame. Occupied = log-odds >= the tree's occupancy threshold; unknown
  // space is free. Inner nodes must be up to date (updateInnerOccupancy() after lazy updates).
  // The tree must not be modified while it is set here.
  Status SetEnvironment(std::shared_ptr<const octomap::OcTree> tree,
                        const Eigen::Isometry3d& T_base_map = Eigen::Isometry3d::Identity());
  // Extra static boxes (full extents size_m, centred at T_base_box).
  Status AddBox(const std::string& name, const Eigen::Isometry3d& T_base_box,
                const Eigen::Vector3d& size_m);
  void ClearBoxes();

  // True if q collides (or is not finite); *report (optional) says which link hit what.
  bool InCollision(const Vector6d& q, CollisionReport* report = nullptr);

  // Checks every segment densely (see max_joint_step_rad), in path order, and stops at the
  // first collision. Ok when collision free; kCollision with the segment in the message when
  // not; kInvalidArgument for an empty path or non-finite values. *report is optional.
  Status CheckPath(const std::vector<Vector6d>& q_waypoints, PathReport* report = nullptr);

  // Checks a densely sampled path (TimedTrajectory::q, what is executed): samples are skipped
  // while they stay within max_joint_step_rad (inf-norm) of the last checked configuration, so
  // the checked configurations are as dense as CheckPath's, wider gaps are interpolated as in
  // CheckPath, and the last sample is always checked. On a collision, report->segment_index is
  // the index of the sample at or just before it (fraction 0). Same statuses as CheckPath.
  Status CheckSampledPath(const std::vector<Vector6d>& q_samples, PathReport* report = nullptr);

  // InCollision's verdict at q and, when q is free, the clearance bounds into *out (resized to
  // the shape and pair counts; no allocation once it has them). True when free; false (with
  // *report filled) when q collides, is not finite, or out is null.
  bool ClearanceAt(const Vector6d& q, Clearance* out, CollisionReport* report = nullptr);

  const Config& config() const { return config_; }
  const LinkKinematics& kinematics() const { return kinematics_; }
  // The checked primitives (link index into kinematics().links(), geometry unpadded), in the
  // order of Clearance::shape_m; the self pairs as indices into them.
  const std::vector<int>& shape_links() const { return shape_links_; }
  const std::vector<LinkShape>& shape_geometry() const { return shape_geometry_; }
  const std::vector<std::pair<int, int>>& self_pair_shapes() const { return self_pairs_; }
  // Counts every change of what the arm must not touch (SetEnvironment, AddBox, ClearBoxes): a
  // cache of verdicts (ArmLatticeMask) is valid while it is unchanged.
  std::uint64_t environment_version() const { return environment_version_; }
  // The padded AABBs (base frame) of the shapes checked against the octree and boxes, at q (the
  // boxes CheckCurrent's broad phase tests), into *out (resized; no allocation once it has the
  // size). Moves the checker's shapes to q, like InCollision.
  void EnvironmentAabbs(const Vector6d& q, std::vector<Eigen::AlignedBox3d>* out);
  // False only when the base-frame box [lo, hi] holds no obstacle: no occupied octree leaf (the
  // broad phase's summed-volume table; true when the checker has none) and no box's AABB.
  bool EnvironmentMayTouch(const Eigen::Vector3d& lo_base, const Eigen::Vector3d& hi_base) const;
  // The broad phase alone at q: false only when no shape checked against the map can touch it
  // (no occupied leaf in any padded shape's AABB, or else in any of its slices; no box AABB).
  bool EnvironmentMayTouchAt(const Vector6d& q);
  // The map-independent part of InCollision at q: the table and self collision only.
  bool InStaticCollision(const Vector6d& q);
  // Link poses at the configuration last checked (InCollision, ClearanceAt, the path checks).
  const std::vector<Eigen::Isometry3d>& last_link_poses() const { return T_base_link_; }
  // FCL distance queries made by ClearanceAt since Create().
  long distance_queries() const { return distance_queries_; }
  // Shape-vs-octree queries that reached FCL's octree traversal (the costly narrow phase), since
  // Create(): what the broad phase could not settle.
  long octree_narrow_phase_calls() const { return octree_narrow_phase_calls_; }
  // Link-name pairs checked for self collision.
  std::vector<std::pair<std::string, std::string>> SelfCollisionPairs() const;

 private:
  struct ShapeSlot;
  struct BoxSlot;
  CollisionChecker();
  Status Build();
  void UpdateShapePoses(const Vector6d& q);
  // environment = false: the table and self collision only (InStaticCollision).
  bool CheckCurrent(CollisionReport* report, bool environment = true);
  void FillContactPoint(const fcl::CollisionObject<double>* a, const fcl::CollisionObject<double>* b,
                        CollisionReport* report);

  Config config_;
  LinkKinematics kinematics_;
  std::vector<ShapeSlot> shapes_;
  std::vector<int> shape_links_;
  std::vector<LinkShape> shape_geometry_;
  long distance_queries_ = 0;
  std::vector<std::pair<int, int>> self_pairs_;  // indices into shapes_
  std::vector<BoxSlot> boxes_;
  std::shared_ptr<const octomap::OcTree> tree_;
  std::unique_ptr<fcl::CollisionObject<double>> octree_object_;
  std::unique_ptr<fcl::CollisionRequest<double>> request_;
  std::unique_ptr<fcl::CollisionResult<double>> result_;
  std::vector<Eigen::Isometry3d> T_base_link_;  // workspace, one per link
  // Broad phase: occupied-leaf counts, summed over [0, i) x [0, j) x [0, k) voxels of the grid
  // whose voxel (0, 0, 0) is octree voxel index occ_origin_ (index = floor(coord / res), map
  // frame); dims occ_n_ (+1 per axis in the table). Empty = no broad phase.
  struct OccupancySums;
  std::unique_ptr<OccupancySums> occ_sums_;
  std::unique_ptr<fcl::CollisionObject<double>> voxel_object_;  // one occupied voxel, for ClearanceAt
  long octree_narrow_phase_calls_ = 0;
  std::uint64_t environment_version_ = 0;
  Eigen::Isometry3d T_map_base_ = Eigen::Isometry3d::Identity();
  // True if the base-frame box [lo, hi] may touch an occupied leaf (always true without a table).
  bool MayTouchOctree(const Eigen::Vector3d& lo_base, const Eigen::Vector3d& hi_base) const;
  // The same question for the padded primitive cut into slices along its long axis: far tighter
  // than its AABB when it is tilted (cylinders, boxes; a sphere answers true).
  // inflate_m grows every slice box (a lower bound on clearance when the answer is false).
  bool SlicesMayTouchOctree(const ShapeSlot& slot, double inflate_m = 0.0) const;
  // Clearance bounds (collision_clearance.cc).
  double FclDistance(const fcl::CollisionObject<double>* a, const fcl::CollisionObject<double>* b);
  double OctreeClearance(const ShapeSlot& slot);
  double VoxelClearance(const ShapeSlot& slot, double within_m);
};

}  // namespace pathformer
