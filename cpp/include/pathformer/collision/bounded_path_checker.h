// Conservative collision check of a joint-space polyline (a timed trajectory's servo samples, or
// joint waypoints) at the resolution a bound requires rather than at a fixed joint step.
//
// At a checked configuration a, CollisionChecker::ClearanceAt gives, per shape, lower bounds on
// its distance to the boxes and octree and to the table, and per self pair on the pair's
// distance. SweptMotionBound (anchored at a) bounds how far each shape can have moved at any q
// with |q - a| <= E component-wise, all motion and vertical motion, non-decreasing in E. So
// while the running envelope E of the samples since a keeps every shape's bound below its
// clearance (and the sum of a pair's bounds below the pair's), every configuration of the
// polyline up to there is collision free: on a straight piece |q - a| never exceeds its
// value at the piece's ends. Where the polyline leaves that set, the check places the next
// checked configuration on the polyline just inside it (bisection) and repeats from there.
// Nothing is skipped that the bound does not cover: where this check says free, the whole
// polyline (not only its samples) is free for the checker's model;
// CollisionChecker::CheckSampledPath checks every max_joint_step_rad instead and can miss what
// lies between its checks.
//
// Near contact the certified steps shrink with the clearance; a checked configuration whose
// clearance bound is below min_clearance_m certifies nothing around it, and the path is reported
// as colliding there (conservative: the padded model is then within min_clearance_m of
// something). Not thread-safe (uses the checker's workspace); no allocation per configuration.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "pathformer/collision/collision_checker.h"
#include "pathformer/collision/swept_motion_bound.h"
#include "pathformer/common/status.h"

namespace pathformer {

class BoundedPathChecker {
 public:
  struct Config {
    // Smallest clearance bound (m) that certifies a step (see above). 0.2 mm: below the map's
    // noise by far, and reached in practice only by paths that graze the padded model.
    double min_clearance_m = 2e-4;
    // Bisection steps placing a checked configuration on a polyline piece (2^-16 of the piece).
    int bisection_steps = 16;
    // Checked configurations per path at most; beyond, the path counts as colliding.
    int max_checks = 200000;
  };

  // `checker` is borrowed and must outlive this object; its environment is read at every check.
  static Status Create(CollisionChecker* checker, const Config& config, std::unique_ptr<BoundedPathChecker>* out);

  // CollisionChecker::CheckSampledPath's contract (Ok when free, kCollision with the sample at or
  // just before the collision in report->segment_index, kInvalidArgument for an empty or
  // non-finite path), over the polyline through all samples.
  // report->num_configurations_checked counts the configurations ClearanceAt evaluated.
  Status CheckSampledPath(const std::vector<Vector6d>& q_samples, PathReport* report = nullptr);

  const Config& config() const { return config_; }
  const SweptMotionBound& motion_bound() const { return bound_; }
  // Paths reported as colliding only because a clearance fell below min_clearance_m (no
  // configuration found in collision), since Create().
  long uncertified_paths() const { return uncertified_paths_; }

 private:
  BoundedPathChecker(CollisionChecker* checker, const Config& config);
  // Evaluates the clearance at q and makes it the anchor. False (with *report filled) when q
  // collides or certifies nothing.
  bool SetAnchor(const Vector6d& q, PathReport* report);
  // Every configuration within envelope e of the anchor is certified free.
  bool Certified(const Vector6d& e);

  CollisionChecker* checker_;
  Config config_;
  SweptMotionBound bound_;
  SweptMotionBound::AnchorMatrix anchor_levers_;  // D at the anchor
  std::vector<double> shape_bound_m_;              // per shape, all motion, for the pairs
  double inf_radius_rad_ = 0.0;  // max_j e_j below this is certified for every constraint
  Vector6d anchor_ = Vector6d::Zero();
  CollisionChecker::Clearance clearance_;
  long uncertified_paths_ = 0;
};

}  // namespace pathformer
