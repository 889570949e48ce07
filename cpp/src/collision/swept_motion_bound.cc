#include "pathformer/collision/swept_motion_bound.h"

#include <algorithm>
#include <cmath>

namespace pathformer {
namespace {

// Distance from point x to the line through the origin along unit axis a.
double DistanceToAxis(const Eigen::Vector3d& x, const Eigen::Vector3d& a) {
  return (x - x.dot(a) * a).norm();
}

}  // namespace

double SweptMotionBound::BoundingRadius(const LinkShape& shape, double padding_m) {
  switch (shape.type) {
    case LinkShape::Type::kSphere:
      return shape.radius_m + padding_m;
    case LinkShape::Type::kCylinder: {
      const double r = shape.radius_m + padding_m, h = 0.5 * shape.length_m + padding_m;
      return std::sqrt(r * r + h * h);
    }
    case LinkShape::Type::kBox:
    default:
      return (0.5 * shape.size_m + Eigen::Vector3d::Constant(padding_m)).norm();
  }
}

SweptMotionBound::SweptMotionBound(const LinkKinematics& kinematics, const std::vector<int>& shape_links,
                                   const std::vector<LinkShape>& shapes, double padding_m) {
  const int n = static_cast<int>(std::min(shape_links.size(), shapes.size()));
  levers_.setZero(n, LinkKinematics::kNumJoints);
  const std::vector<LinkInfo>& links = kinematics.links();
  // Largest travel of a prismatic joint (how much longer it can make the chain).
  auto travel = [&](const LinkInfo& l) {
    if (l.joint_type != LinkInfo::JointType::kPrismatic || l.joint_index < 0) return 0.0;
    return std::max(std::abs(kinematics.lower_rad()[l.joint_index]), std::abs(kinematics.upper_rad()[l.joint_index]));
  };
  shape_links_.assign(shape_links.begin(), shape_links.begin() + n);
  centres_.resize(n);
  rho_.resize(n);
  quad_.assign(n, 0.0);
  invariant_.assign(static_cast<std::size_t>(n) * LinkKinematics::kNumJoints, false);
  for (int s = 0; s < n; ++s) {
    centres_[s] = shapes[s].T_link_shape.translation();
    rho_[s] = BoundingRadius(shapes[s], padding_m);
  }
  std::vector<Eigen::Isometry3d> T0;
  kinematics.ComputeLinkPoses(Vector6d::Zero(), &T0);
  for (int l = 0; l < kinematics.num_links(); ++l) {
    const int j = links[l].joint_index;
    if (j < 0 || j >= LinkKinematics::kNumJoints) continue;
    joint_link_[j] = l;
    joint_axis_[j] = links[l].axis;
    joint_prismatic_[j] = links[l].joint_type == LinkInfo::JointType::kPrismatic;
    bool fixed_axis = true;  // no movable joint above: the axis never turns in the base frame
    for (int a = links[l].parent; a >= 0 && fixed_axis; a = links[a].parent) fixed_axis = links[a].joint_index < 0;
    if (fixed_axis && !joint_prismatic_[j]) {
      const double az = (T0[l].linear() * links[l].axis).z();
      vertical_factor_[j] = std::sqrt(std::max(0.0, 1.0 - az * az));
    }
  }
  std::vector<int> path;  // the shape's link, its parent, ..., the root
  for (int s = 0; s < n; ++s) {
    const int link = shape_links[s];
    if (link < 0 || link >= kinematics.num_links()) continue;
    path.clear();
    for (int l = link; l >= 0; l = links[l].parent) path.push_back(l);
    const Eigen::Vector3d c = shapes[s].T_link_shape.translation();  // in the link's frame
    const double rho = BoundingRadius(shapes[s], padding_m);
    // tail = bound on |p - origin of path[i]| for the current i (grows as we walk up).
    double tail = c.norm() + rho;
    for (std::size_t i = 0; i < path.size(); ++i) {
      const LinkInfo& l = links[path[i]];
      if (i > 0) {
        // Moving up one link: from the origin of path[i-1] to the origin of path[i].
        const LinkInfo& child = links[path[i - 1]];
        if (l.joint_index >= 0 && l.joint_type == LinkInfo::JointType::kRevolute) {
          // The child's origin is fixed in l's frame (up to its own prismatic travel): its
          // distance to l's axis is exact, the rest of the chain is bounded by `tail`.
          const Eigen::Vector3d x = child.T_parent_joint.translation();
          levers_(s, l.joint_index) += DistanceToAxis(x, l.axis) + travel(child) + tail;
        }
        tail += child.T_parent_joint.translation().norm() + travel(child);
      } else if (l.joint_index >= 0 && l.joint_type == LinkInfo::JointType::kRevolute) {
        // The shape's own link: its points are fixed in the frame the axis is fixed in. A sphere
        // or cylinder centred on the axis (and, for a cylinder, along it) occupies the same
        // space at every angle of this joint: the joint does not move the shape as a set.
        const LinkShape& sh = shapes[s];
        const bool on_axis = DistanceToAxis(c, l.axis) < 1e-9;
        const bool along = sh.type == LinkShape::Type::kSphere ||
                           (sh.type == LinkShape::Type::kCylinder &&
                            (sh.T_link_shape.linear().col(2).cross(l.axis)).norm() < 1e-9);
        if (on_axis && along) {
          invariant_[s * LinkKinematics::kNumJoints + l.joint_index] = true;
        } else {
          levers_(s, l.joint_index) += DistanceToAxis(c, l.axis) + rho;
        }
      }
      if (l.joint_index >= 0 && l.joint_type == LinkInfo::JointType::kPrismatic) levers_(s, l.joint_index) += 1.0;
    }
    double suffix = 0.0;
    for (int j = LinkKinematics::kNumJoints - 1; j >= 0; --j) {
      quad_[s] += 0.5 * suffix;
      suffix += levers_(s, j);
    }
  }
}

void SweptMotionBound::AnchorLevers(const std::vector<Eigen::Isometry3d>& T_base_link, AnchorMatrix* D) const {
  const int n = num_shapes();
  D->resize(n, LinkKinematics::kNumJoints);
  for (int s = 0; s < n; ++s) {
    const Eigen::Vector3d c = T_base_link[shape_links_[s]] * centres_[s];
    for (int j = 0; j < LinkKinematics::kNumJoints; ++j) {
      if (levers_(s, j) <= 0.0 || joint_link_[j] < 0) {
        (*D)(s, j) = 0.0;  // joint j does not move s
      } else if (joint_prismatic_[j]) {
        (*D)(s, j) = 1.0;
      } else {
        const Eigen::Isometry3d& T = T_base_link[joint_link_[j]];
        // Never above the configuration-free lever (both bound the same distance).
        (*D)(s, j) = std::min(levers_(s, j), DistanceToAxis(c - T.translation(), T.linear() * joint_axis_[j]) + rho_[s]);
      }
    }
  }
}

void SweptMotionBound::Displacements(int s, const AnchorMatrix& D, const Vector6d& e, double* all_m,
                                     double* vertical_m) const {
  double suffix = 0.0, all = 0.0, vertical = 0.0;
  for (int j = LinkKinematics::kNumJoints - 1; j >= 0; --j) {
    const double term = e[j] * (D(s, j) + 0.5 * suffix);
    all += term;
    vertical += vertical_factor_[j] * term;
    suffix += levers_(s, j) * e[j];
  }
  // The configuration-free bound holds as well (and is the smaller one for long motions).
  const double free_bound = levers_.row(s).dot(e);
  *all_m = std::min(all, free_bound);
  *vertical_m = std::min(vertical, free_bound);
}

double SweptMotionBound::Displacement(int s, const AnchorMatrix& D, const Vector6d& e) const {
  double all = 0.0, vertical = 0.0;
  Displacements(s, D, e, &all, &vertical);
  return all;
}

}  // namespace pathformer
