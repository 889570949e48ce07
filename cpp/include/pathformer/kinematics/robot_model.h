// The arm as a constant kinematic model read from its URDF (models/robots/lite6.urdf is the only
// robot description): a KDL::Chain from the URDF root link to the TCP link, the six movable joints'
// names and limits. urdfdom parses the file; the chain is built here by walking the model from the
// tip link up to the root (kdl_parser is not available on the target distribution).
//
// Frames: "base" is the URDF root link (link_base, z up, origin on the table plane); "tcp" is the
// fingertip centre, tool z axis pointing out of the gripper. Units: metres, radians, rad/s.
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <kdl/chain.hpp>

#include "pathformer/common/status.h"

namespace pathformer {

class RobotModel {
 public:
  static constexpr int kDof = 6;
  using JointVector = Eigen::Matrix<double, kDof, 1>;
  // Rows 0-2: linear velocity of the TCP point, rows 3-5: angular velocity, both in the base frame.
  using Jacobian = Eigen::Matrix<double, 6, kDof>;

  static constexpr const char* kDefaultTipLink = "tcp";

  // Reads a URDF file and builds the chain root -> `tip_link`. Missing file: kNotFound; malformed
  // XML/URDF, no such tip link, unsupported joint types or a DOF other than kDof: kInvalidArgument.
  static Status Load(const std::string& urdf_path, RobotModel* out);
  static Status Load(const std::string& urdf_path, const std::string& tip_link, RobotModel* out);
  // Same from URDF text; `source` names it in error messages.
  static Status LoadFromXml(const std::string& urdf_xml, const std::string& source,
                            const std::string& tip_link, RobotModel* out);

  bool loaded() const { return chain_.getNrOfJoints() == kDof; }

  // T_base_tcp at joint angles q. Non-finite q: kInvalidArgument. Joint limits are not checked
  // (FK is defined everywhere); use WithinLimits for that.
  Status Forward(const JointVector& q, Eigen::Isometry3d* T_base_tcp) const;

  // Hot-path variant for solvers: no validation, no allocation. Fills the pose and, if J is not
  // null, the geometric Jacobian of the TCP in the base frame. Precondition: loaded().
  void ForwardWithJacobian(const JointVector& q, Eigen::Isometry3d* T_base_tcp, Jacobian* J) const;

  // True iff lower + margin <= q <= upper - margin for every joint (and q is finite).
  bool WithinLimits(const JointVector& q, double margin_rad = 0.0) const;

  const KDL::Chain& chain() const { return chain_; }
  const std::array<std::string, kDof>& joint_names() const { return joint_names_; }
  const JointVector& lower_rad() const { return lower_rad_; }
  const JointVector& upper_rad() const { return upper_rad_; }
  const JointVector& velocity_limit_rad_s() const { return velocity_limit_rad_s_; }
  const std::string& root_link() const { return root_link_; }
  const std::string& tip_link() const { return tip_link_; }
  // Position of the first movable joint's axis point in the base frame (fixed for any q) and an
  // upper bound on the distance from it to the TCP for any q: cheap unreachability test.
  const Eigen::Vector3d& reach_centre_base() const { return reach_centre_base_; }
  double max_reach_m() const { return max_reach_m_; }

 private:
  KDL::Chain chain_;
  std::array<std::string, kDof> joint_names_;
  JointVector lower_rad_ = JointVector::Zero();
  JointVector upper_rad_ = JointVector::Zero();
  JointVector velocity_limit_rad_s_ = JointVector::Zero();
  std::string root_link_;
  std::string tip_link_;
  Eigen::Vector3d reach_centre_base_ = Eigen::Vector3d::Zero();
  double max_reach_m_ = 0.0;
};

// Rotation angle (rad, in [0, pi]) between the tool z axis of T_base_tcp and -z of the base.
double ToolDownAngleError(const Eigen::Isometry3d& T_base_tcp);
// Heading of the tool x axis projected on the base xy plane, atan2(x.y, x.x) (rad). With the tool
// pointing down this is the only free orientation parameter ("yaw").
double ToolYaw(const Eigen::Isometry3d& T_base_tcp);
// The tool-down orientation with a given yaw: z = -z_base, x = (cos yaw, sin yaw, 0).
Eigen::Matrix3d ToolDownRotation(double yaw_rad);

}  // namespace pathformer
