// Forward kinematics of every URDF link plus its collision primitives, for the collision checker.
// Deliberately independent of the kinematics area (KDL): a tree walk over the URDF joints
// (origin xyz/rpy, then the joint motion about/along its axis), so FCL shapes and link frames
// come straight from the one robot description.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/common/status.h"

namespace pathformer {

using Vector6d = Eigen::Matrix<double, 6, 1>;

// One URDF <collision> element, in its link's frame. Shapes are centred on T_link_shape's origin;
// cylinders are along the shape z axis (URDF and FCL agree on both conventions).
struct LinkShape {
  enum class Type { kSphere, kCylinder, kBox };
  Type type = Type::kBox;
  double radius_m = 0.0;                           // sphere, cylinder
  double length_m = 0.0;                           // cylinder
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  // box full extents
  Eigen::Isometry3d T_link_shape = Eigen::Isometry3d::Identity();
};

struct LinkInfo {
  std::string name;
  int parent = -1;        // index into links(); -1 for the root
  int joint_index = -1;   // index into q of the joint above this link; -1 for fixed or root
  enum class JointType { kFixed, kRevolute, kPrismatic };
  JointType joint_type = JointType::kFixed;
  std::string joint_name;  // empty for the root
  Eigen::Isometry3d T_parent_joint = Eigen::Isometry3d::Identity();  // joint origin in parent
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();                   // unit, joint frame
  std::vector<LinkShape> shapes;
};

class LinkKinematics {
 public:
  static constexpr int kNumJoints = 6;

  // Parses a URDF (file or XML text). The tree must have exactly kNumJoints movable joints
  // (revolute / continuous / prismatic; fixed joints are folded in as links with no DOF);
  // q is ordered by a depth-first walk from the root, which for a serial arm is joint1..joint6.
  // Mesh collision geometry is rejected (the Lite 6 description uses primitives only).
  static Status FromUrdfFile(const std::string& urdf_path, LinkKinematics* out);
  static Status FromUrdfString(const std::string& urdf_xml, LinkKinematics* out);

  // Links in depth-first order: every parent precedes its children; links()[0] is the root.
  const std::vector<LinkInfo>& links() const { return links_; }
  int num_links() const { return static_cast<int>(links_.size()); }
  // Index of the named link, or -1.
  int FindLink(const std::string& name) const;

  const std::vector<std::string>& joint_names() const { return joint_names_; }
  const Vector6d& lower_rad() const { return lower_rad_; }
  const Vector6d& upper_rad() const { return upper_rad_; }
  const Vector6d& max_velocity_rad_s() const { return max_velocity_rad_s_; }

  // T_base_link[i] = pose of links()[i] in the root (base) frame. Resizes *T_base_link to
  // num_links() (no allocation once it has that size). q is not range-checked here.
  void ComputeLinkPoses(const Vector6d& q, std::vector<Eigen::Isometry3d>* T_base_link) const;

  // True when links a and b are joined directly by one joint (parent/child).
  bool Adjacent(int a, int b) const;
  // Number of joints on the tree path between links a and b (0 for a == b).
  int JointDistance(int a, int b) const;

 private:
  std::vector<LinkInfo> links_;
  std::vector<std::string> joint_names_;
  Vector6d lower_rad_ = Vector6d::Zero();
  Vector6d upper_rad_ = Vector6d::Zero();
  Vector6d max_velocity_rad_s_ = Vector6d::Zero();
};

}  // namespace pathformer
