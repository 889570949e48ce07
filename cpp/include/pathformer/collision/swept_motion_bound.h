// A configuration-independent bound on how far any point of a link's collision primitive moves
// when the arm moves along a straight joint-space segment, from the robot description alone.
//
// For a revolute joint j and a point p of shape s, the speed of p due to joint j is |q_j'| times
// p's distance to joint j's axis. That distance changes with the joints between j and s, but it
// never exceeds lever(s, j): the distance from the axis to the next joint's origin (fixed in
// joint j's frame) plus the lengths of the links further down the chain (rotations keep them)
// plus the shape's own reach from its link origin. Integrating along q(t) = q_a + t (q_b - q_a):
//
//   |p(q_b) - p(q_a)| <= sum_j lever(s, j) |q_b,j - q_a,j|     (every point of s, every q_a)
//
// What is bounded is the space the shape occupies: a sphere or cylinder centred on (and along)
// the axis of its own link's joint occupies the same space at every angle of that joint, so that
// joint gets lever 0 for it (InvariantUnder), though its points turn.
// A prismatic joint moves every point below it by exactly |dq_j| (lever 1) and lengthens the
// chain by its largest travel. Static shapes (no movable joint above them) have lever 0.
//
// Tighter, at a known configuration a (AnchorLevers): D(s, j) = the distance from joint j's axis
// to shape s at a. Seen from joint j's link, s moves only by the joints below j, so along the
// straight segment its distance to the axis grows by at most t sum_{k > j} lever(s, k) |dq_k|:
//
//   |p(q) - p(a)| <= sum_j e_j (D(s, j) + 1/2 sum_{k > j} lever(s, k) e_k),   e = |q - a|
//
// (Displacement with D; the smaller of it and the configuration-free bound is used). Both are
// non-decreasing in every e_j, so a polyline whose configurations
// all have |q - a| <= E component-wise moves s by at most its value at E. Vertical motion (the
// table): a joint whose axis is fixed in the base frame moves points vertically at most
// sin(axis tilt) times as fast (0 for a vertical joint1).
// The lever arms are read from LinkKinematics (the URDF): nothing here is Lite 6 specific.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "pathformer/collision/link_kinematics.h"

namespace pathformer {

class SweptMotionBound {
 public:
  using LeverRow = Eigen::Matrix<double, 1, LinkKinematics::kNumJoints>;

  SweptMotionBound() = default;
  // One row per shape: shapes[i] belongs to link shape_links[i] of `kinematics`; every shape is
  // taken as inflated by padding_m (use the largest padding any check applies to it). Invalid
  // link indices give a zero row (and are a caller bug: the checker builds these lists itself).
  SweptMotionBound(const LinkKinematics& kinematics, const std::vector<int>& shape_links,
                   const std::vector<LinkShape>& shapes, double padding_m);

  int num_shapes() const { return static_cast<int>(levers_.rows()); }
  // lever(s, j), metres per radian (revolute) or metres per metre (prismatic); >= 0.
  double lever(int shape, int joint) const { return levers_(shape, joint); }
  const LeverRow lever_row(int shape) const { return levers_.row(shape); }
  // True when joint j leaves the space shape s occupies unchanged (lever 0 though its points turn).
  bool InvariantUnder(int shape, int joint) const {
    return invariant_[static_cast<std::size_t>(shape) * LinkKinematics::kNumJoints + joint];
  }
  // The bound above for shape s and abs_dq = |q_b - q_a| (component-wise), metres.
  double Displacement(int shape, const Vector6d& abs_dq) const { return levers_.row(shape).dot(abs_dq); }
  // All shapes at once into *out (resized to num_shapes(); no allocation once it has that size).
  void Displacements(const Vector6d& abs_dq, Eigen::VectorXd* out) const { out->noalias() = levers_ * abs_dq; }

  using AnchorMatrix = Eigen::Matrix<double, Eigen::Dynamic, LinkKinematics::kNumJoints, Eigen::RowMajor>;
  // D(s, j) at the configuration whose link poses are T_base_link (LinkKinematics::
  // ComputeLinkPoses); *D is resized to num_shapes() rows (no allocation once it has them).
  void AnchorLevers(const std::vector<Eigen::Isometry3d>& T_base_link, AnchorMatrix* D) const;
  // The anchored bound above for shape s and envelope e (all motion / vertical motion only).
  double Displacement(int shape, const AnchorMatrix& D, const Vector6d& e) const;
  void Displacements(int shape, const AnchorMatrix& D, const Vector6d& e, double* all_m, double* vertical_m) const;
  // 1/2 sum_j sum_{k > j} lever(s, k): with A = sum_j D(s, j) the anchored bound is at most
  // A e + B e^2 for e = max_j e_j (and the configuration-free one sum_j lever(s, j) e).
  double QuadraticCoefficient(int shape) const { return quad_[shape]; }

  // Largest distance from a shape's centre to a point of it, inflated by padding_m.
  static double BoundingRadius(const LinkShape& shape, double padding_m);

 private:
  Eigen::Matrix<double, Eigen::Dynamic, LinkKinematics::kNumJoints, Eigen::RowMajor> levers_;
  std::vector<int> shape_links_;
  std::vector<Eigen::Vector3d> centres_;  // shape centre in its link's frame
  std::vector<double> rho_;               // bounding radius (padded)
  std::vector<double> quad_;              // 1/2 sum_j sum_{k > j} lever(s, k)
  std::vector<bool> invariant_;           // [shape * kNumJoints + joint]
  // Per joint: the link it moves, its axis (link frame), whether it is prismatic, and its
  // vertical-speed factor (sin of the axis tilt when the axis is fixed in the base frame, else 1).
  int joint_link_[LinkKinematics::kNumJoints] = {-1, -1, -1, -1, -1, -1};
  Eigen::Vector3d joint_axis_[LinkKinematics::kNumJoints];
  bool joint_prismatic_[LinkKinematics::kNumJoints] = {};
  double vertical_factor_[LinkKinematics::kNumJoints] = {1, 1, 1, 1, 1, 1};
};

}  // namespace pathformer
