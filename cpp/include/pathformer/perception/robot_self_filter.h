// The arm's own surfaces in a depth frame: a point inside any URDF collision primitive of the
// robot at the measured joint state, grown by padding_m, is the robot seeing itself and is not a
// tabletop object (a real camera sees the arm; the twin's by default does not).
//
// SetJoints(q) poses every primitive (LinkKinematics, the one robot description) and keeps, per
// primitive, its base-to-shape transform and padded extents, plus one bounding box of them all
// for a quick reject, so Contains() costs a box test for most points and allocates nothing.
#pragma once

#include <vector>

#include <Eigen/Geometry>

#include "pathformer/collision/link_kinematics.h"
#include "pathformer/common/status.h"

namespace pathformer {

class RobotSelfFilter {
 public:
  struct Config {
    // Grown by this much: the description's primitives against the real (or rendered) surface,
    // depth noise, and the joint state's age against the frame's.
    double padding_m = 0.02;
    // Leave the tool out (the deepest link with collision shapes, the Lite 6's gripper): a held
    // object sits against it, and the daemon must keep seeing that object move with the gripper
    // (a slip). Padded, the gripper's box would swallow a held cube's top face.
    bool keep_tool = true;
  };

  explicit RobotSelfFilter(const LinkKinematics& kinematics) : RobotSelfFilter(kinematics, Config{}) {}
  RobotSelfFilter(const LinkKinematics& kinematics, const Config& config);

  // The joint state the frame was taken at. kInvalidArgument for a non-finite q.
  Status SetJoints(const Vector6d& q);
  bool has_joints() const { return posed_; }

  // Whether a base-frame point lies inside the padded robot. False before SetJoints.
  bool Contains(const Eigen::Vector3f& p_base) const;

 private:
  struct Posed {
    Eigen::Matrix3f R_shape_base;   // base -> shape rotation
    Eigen::Vector3f t_shape_base;
    LinkShape::Type type;
    Eigen::Vector3f half;           // box: padded half extents; cylinder: (r, r, half length) padded; sphere: r
  };
  const LinkKinematics& kinematics_;
  Config config_;
  std::vector<Eigen::Isometry3d> T_base_link_;
  std::vector<Posed> shapes_;
  Eigen::Vector3f lo_ = Eigen::Vector3f::Zero(), hi_ = Eigen::Vector3f::Zero();
  bool posed_ = false;
};

}  // namespace pathformer
