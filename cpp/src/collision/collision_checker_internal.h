// Private state of CollisionChecker shared by its implementation files (collision_checker.cc:
// set-up and the yes/no checks; collision_clearance.cc: clearance lower bounds). Not installed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <fcl/fcl.h>

#include "pathformer/collision/collision_checker.h"

namespace pathformer {

// One URDF collision primitive of one link: a padded FCL object for the environment and an
// unpadded one for self collision, both re-posed in place every check.
struct CollisionChecker::ShapeSlot {
  int link = -1;
  LinkShape shape;
  bool check_environment = true;  // octree + boxes
  bool check_table = true;
  std::unique_ptr<fcl::CollisionObjectd> env_object;
  std::unique_ptr<fcl::CollisionObjectd> self_object;
  Eigen::Isometry3d T_base_shape = Eigen::Isometry3d::Identity();
};

struct CollisionChecker::OccupancySums {
  double resolution_m = 0.0;
  Eigen::Vector3i origin = Eigen::Vector3i::Zero();  // octree voxel index of grid voxel (0, 0, 0)
  Eigen::Vector3i n = Eigen::Vector3i::Zero();       // grid voxels per axis
  std::vector<std::int32_t> sums;                     // (n + 1)^3 summed-volume table
  std::size_t At(int i, int j, int k) const {
    return (static_cast<std::size_t>(i) * (n.y() + 1) + j) * (n.z() + 1) + k;
  }
};

struct CollisionChecker::BoxSlot {
  std::string name;
  std::unique_ptr<fcl::CollisionObjectd> object;
};

namespace collision_internal {

// Lowest z (base frame) of a primitive posed at T_base_shape, unpadded.
double LowestZ(const LinkShape& shape, const Eigen::Isometry3d& T_base_shape);

// Marks *report (optional) as an invalid input (a non-finite configuration, or what an FCL
// exception says in `what`): every check treats it as a collision.
void ReportInvalidInput(CollisionReport* report, const char* what = "");

}  // namespace collision_internal
}  // namespace pathformer
