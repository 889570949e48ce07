#include "pathformer/kinematics/robot_model.h"

#include <cmath>
#include <exception>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include <kdl/frames.hpp>
#include <kdl/joint.hpp>
#include <kdl/segment.hpp>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

namespace pathformer {
namespace {

KDL::Frame ToKdl(const urdf::Pose& pose) {
  const urdf::Rotation& r = pose.rotation;
  const urdf::Vector3& p = pose.position;
  return KDL::Frame(KDL::Rotation::Quaternion(r.x, r.y, r.z, r.w), KDL::Vector(p.x, p.y, p.z));
}

Eigen::Isometry3d ToEigen(const KDL::Frame& f) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = f.M(r, c);
    T.translation()(r) = f.p(r);
  }
  return T;
}

Eigen::Vector3d ToEigen(const KDL::Vector& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }

// Pose of a segment at joint value q, root -> tip. Same as KDL::Segment::pose(q) for the joint
// types built here, but without KDL::Joint's mutable pose cache, so that one const model can be
// used from several threads. Invariant (Load): movable joints are RotAxis with a unit axis,
// scale 1 and offset 0.
KDL::Frame SegmentPose(const KDL::Segment& seg, double q) {
  const KDL::Joint& joint = seg.getJoint();
  if (joint.getType() == KDL::Joint::None) return seg.getFrameToTip();
  const KDL::Vector o = joint.JointOrigin();
  const KDL::Rotation R = KDL::Rotation::Rot2(joint.JointAxis(), q);
  return KDL::Frame(R, o - R * o) * seg.getFrameToTip();
}

}  // namespace

Status RobotModel::Load(const std::string& urdf_path, RobotModel* out) {
  return Load(urdf_path, kDefaultTipLink, out);
}

Status RobotModel::Load(const std::string& urdf_path, const std::string& tip_link,
                        RobotModel* out) {
  if (out == nullptr) return InvalidArgument("RobotModel::Load: out is null");
  std::ifstream in(urdf_path, std::ios::binary);
  if (!in) return NotFound("cannot open URDF '" + urdf_path + "'");
  std::stringstream buf;
  buf << in.rdbuf();
  if (in.bad()) return NotFound("cannot read URDF '" + urdf_path + "'");
  return LoadFromXml(buf.str(), urdf_path, tip_link, out);
}

Status RobotModel::LoadFromXml(const std::string& urdf_xml, const std::string& source,
                               const std::string& tip_link, RobotModel* out) {
  if (out == nullptr) return InvalidArgument("RobotModel::LoadFromXml: out is null");
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(urdf_xml);
  } catch (const std::exception& e) {
    return InvalidArgument("URDF '" + source + "' could not be parsed: " + e.what());
  }
  if (!model) return InvalidArgument("URDF '" + source + "' is not a valid URDF document");
  urdf::LinkConstSharedPtr tip = model->getLink(tip_link);
  if (!tip) return InvalidArgument("URDF '" + source + "' has no link '" + tip_link + "'");

  // Tip -> root walk; every link but the root has exactly one parent joint.
  std::vector<urdf::JointConstSharedPtr> joints;
  urdf::LinkConstSharedPtr link = tip;
  while (link->getParent()) {
    if (!link->parent_joint) {
      return InvalidArgument("URDF '" + source + "': link '" + link->name +
                             "' has no parent joint");
    }
    joints.push_back(link->parent_joint);
    link = link->getParent();
    if (joints.size() > 1000) return InvalidArgument("URDF '" + source + "': kinematic loop");
  }
  RobotModel m;
  m.root_link_ = link->name;
  m.tip_link_ = tip_link;

  int dof = 0;
  for (auto it = joints.rbegin(); it != joints.rend(); ++it) {
    const urdf::Joint& j = **it;
    const KDL::Frame T_parent_joint = ToKdl(j.parent_to_joint_origin_transform);
    switch (j.type) {
      case urdf::Joint::FIXED:
        m.chain_.addSegment(KDL::Segment(j.child_link_name, KDL::Joint(j.name, KDL::Joint::None),
                                         T_parent_joint));
        break;
      case urdf::Joint::REVOLUTE:
      case urdf::Joint::CONTINUOUS: {
        KDL::Vector axis(j.axis.x, j.axis.y, j.axis.z);
        const double n = axis.Norm();
        if (!(n > 1e-9) || !std::isfinite(n)) {
          return InvalidArgument("URDF '" + source + "': joint '" + j.name + "' has a zero axis");
        }
        axis = axis / n;
        if (dof >= kDof) {
          return InvalidArgument("URDF '" + source + "': more than " + std::to_string(kDof) +
                                 " movable joints between '" + m.root_link_ + "' and '" + tip_link +
                                 "'");
        }
        // KDL joint: rotation about an axis through the joint origin, both in the parent frame;
        // the segment's tip frame is the joint origin frame, so
        // pose(q) = T_parent_joint * Rot(axis, q).
        m.chain_.addSegment(KDL::Segment(
            j.child_link_name,
            KDL::Joint(j.name, T_parent_joint.p, T_parent_joint.M * axis, KDL::Joint::RotAxis),
            T_parent_joint));
        double lower = -std::numeric_limits<double>::infinity();
        double upper = std::numeric_limits<double>::infinity();
        double velocity = 0.0;
        if (j.limits) {
          velocity = j.limits->velocity;
          if (j.type == urdf::Joint::REVOLUTE) {
            lower = j.limits->lower;
            upper = j.limits->upper;
          }
        } else if (j.type == urdf::Joint::REVOLUTE) {
          return InvalidArgument("URDF '" + source + "': revolute joint '" + j.name +
                                 "' has no <limit>");
        }
        if (!(lower < upper) || std::isnan(velocity) || velocity < 0.0) {
          return InvalidArgument("URDF '" + source + "': joint '" + j.name +
                                 "' has invalid limits");
        }
        m.joint_names_[dof] = j.name;
        m.lower_rad_[dof] = lower;
        m.upper_rad_[dof] = upper;
        m.velocity_limit_rad_s_[dof] = velocity;
        ++dof;
        break;
      }
      default:
        return InvalidArgument("URDF '" + source + "': joint '" + j.name +
                               "' has an unsupported type (only revolute, continuous, fixed)");
    }
  }
  if (dof != kDof) {
    return InvalidArgument("URDF '" + source + "': " + std::to_string(dof) +
                           " movable joints between '" + m.root_link_ + "' and '" + tip_link +
                           "', expected " + std::to_string(kDof));
  }

  // Reach bound. A segment's pose is [R, o - R o] * [M, t] (o: joint point, t: tip translation),
  // so |p| <= |t - o| + |o|; for the first movable joint the distance from its axis point o to the
  // tip is exactly |t - o|.
  KDL::Frame T = KDL::Frame::Identity();
  bool seen_movable = false;
  for (const KDL::Segment& seg : m.chain_.segments) {
    const bool movable = seg.getJoint().getType() != KDL::Joint::None;
    if (!seen_movable && !movable) {
      T = T * seg.getFrameToTip();
      continue;
    }
    const KDL::Vector o = seg.getJoint().JointOrigin();
    const KDL::Vector t = seg.getFrameToTip().p;
    if (!seen_movable) {
      m.reach_centre_base_ = ToEigen(T * o);
      m.max_reach_m_ = (t - o).Norm();
      seen_movable = true;
    } else {
      m.max_reach_m_ += (t - o).Norm() + o.Norm();
    }
  }
  *out = std::move(m);
  return Status::Ok();
}

Status RobotModel::Forward(const JointVector& q, Eigen::Isometry3d* T_base_tcp) const {
  if (T_base_tcp == nullptr) return InvalidArgument("RobotModel::Forward: output is null");
  if (!loaded()) return FailedPrecondition("RobotModel::Forward: model not loaded");
  if (!q.allFinite()) return InvalidArgument("RobotModel::Forward: non-finite joint angles");
  ForwardWithJacobian(q, T_base_tcp, nullptr);
  return Status::Ok();
}

void RobotModel::ForwardWithJacobian(const JointVector& q, Eigen::Isometry3d* T_base_tcp,
                                     Jacobian* J) const {
  // Joint axes (unit) and axis points in the base frame, filled on the way down the chain.
  Eigen::Matrix<double, 3, kDof> axes_base;
  Eigen::Matrix<double, 3, kDof> points_base;
  KDL::Frame T = KDL::Frame::Identity();
  int k = 0;
  for (const KDL::Segment& seg : chain_.segments) {
    if (seg.getJoint().getType() == KDL::Joint::None) {
      T = T * seg.getFrameToTip();
      continue;
    }
    if (J != nullptr) {
      axes_base.col(k) = ToEigen(T.M * seg.getJoint().JointAxis());
      points_base.col(k) = ToEigen(T * seg.getJoint().JointOrigin());
    }
    T = T * SegmentPose(seg, q[k]);
    ++k;
  }
  *T_base_tcp = ToEigen(T);
  if (J != nullptr) {
    const Eigen::Vector3d p_tcp = T_base_tcp->translation();
    for (int c = 0; c < kDof; ++c) {
      J->block<3, 1>(0, c) = axes_base.col(c).cross(p_tcp - points_base.col(c));
      J->block<3, 1>(3, c) = axes_base.col(c);
    }
  }
}

bool RobotModel::WithinLimits(const JointVector& q, double margin_rad) const {
  for (int i = 0; i < kDof; ++i) {
    if (!std::isfinite(q[i])) return false;
    if (q[i] < lower_rad_[i] + margin_rad || q[i] > upper_rad_[i] - margin_rad) return false;
  }
  return true;
}

double ToolDownAngleError(const Eigen::Isometry3d& T_base_tcp) {
  // atan2(|z x z_des|, z . z_des) with z_des = (0, 0, -1): accurate for small angles too.
  const Eigen::Vector3d z = T_base_tcp.linear().col(2);
  return std::atan2(std::hypot(z.x(), z.y()), -z.z());
}

double ToolYaw(const Eigen::Isometry3d& T_base_tcp) {
  return std::atan2(T_base_tcp.linear()(1, 0), T_base_tcp.linear()(0, 0));
}

Eigen::Matrix3d ToolDownRotation(double yaw_rad) {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  Eigen::Matrix3d R;
  // Columns: x = (c, s, 0), y = z cross x = (s, -c, 0), z = (0, 0, -1).
  R << c, s, 0.0,  //
      s, -c, 0.0,  //
      0.0, 0.0, -1.0;
  return R;
}

}  // namespace pathformer
