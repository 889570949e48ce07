// Has the arm arrived at the final set-point of a move? The verdict the daemon's settle wait ends
// with, before a grasp, a release and the end of every request.
//
// Why (what the tracking check cannot see): the tracking check (tracking_monitor.h) compares the
// arm with the set-points of the last grace window only. A stream that the arm never executed (the
// adapter dropped it, the controller refused it) but whose set-points stay within
// max_tracking_error_rad of where the arm stands, such as a short reach, passes it at every step:
// only the end of the move shows that the arm is not where it was sent.
//
// Settled: every joint within settled_rad of the set-point (the wait may end early). After the
// wait, arrived (ok): settled, or the TCP within max_tcp_error_m of the set-point's TCP and every
// joint within max_joint_error_rad. The bounds are loose on purpose: contact holds an arm a few
// millimetres off its set-point (fingers closing on an object, a held object set down on a
// surface) and that is an arrival; a move that did not happen is centimetres off.
//
// Invariants: the model is not owned and outlives the check; Check does not allocate.
#pragma once

#include <string>

#include <Eigen/Core>

#include "pathformer/common/status.h"
#include "pathformer/kinematics/robot_model.h"

namespace pathformer {

class ArrivalCheck {
 public:
  using Vector6d = RobotModel::JointVector;
  struct Config {
    double settled_rad = 0.003;        // every joint this close: settled
    double max_tcp_error_m = 0.01;     // after the wait: TCP position error beyond this fails
    double max_joint_error_rad = 0.1;  // after the wait: a joint further than this fails
  };
  struct Report {
    bool settled = false;          // every joint within settled_rad
    bool ok = false;               // settled, or inside both error bounds
    int joint = -1;                // 0-based joint with the largest error
    double joint_error_rad = 0.0;  // its error (absolute)
    double tcp_error_m = 0.0;      // |p_tcp(measured) - p_tcp(set-point)|
  };

  static Status Create(const RobotModel& model, const Config& config, ArrivalCheck* out);
  ArrivalCheck() = default;

  // The verdict for a measured state against the final set-point (both finite; a non-finite or
  // unreachable state is not arrived).
  Report Check(const Vector6d& q_setpoint_rad, const Vector6d& q_measured_rad) const;
  // "the arm is not at the final set-point after 1.00 s: TCP 58.0 mm off (limit 10.0 mm), joint1
  // 0.214 rad off (limit 0.100 rad)": the request's error when !r.ok.
  std::string Describe(const Report& r, double waited_s) const;

  const Config& config() const { return config_; }

 private:
  const RobotModel* model_ = nullptr;
  Config config_;
};

}  // namespace pathformer
