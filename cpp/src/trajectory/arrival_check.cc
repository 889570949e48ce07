#include "pathformer/trajectory/arrival_check.h"

#include <cmath>
#include <cstdio>

namespace pathformer {

Status ArrivalCheck::Create(const RobotModel& model, const Config& c, ArrivalCheck* out) {
  if (!(c.settled_rad > 0.0 && c.settled_rad <= 0.1)) return InvalidArgument("arrival: settled_rad must be in (0, 0.1]");
  if (!(c.max_tcp_error_m > 0.0 && c.max_tcp_error_m <= 0.1)) {
    return InvalidArgument("arrival: max_tcp_error_m must be in (0, 0.1]");
  }
  if (!(c.max_joint_error_rad >= c.settled_rad && c.max_joint_error_rad <= 1.0)) {
    return InvalidArgument("arrival: max_joint_error_rad must be in [settled_rad, 1]");
  }
  out->model_ = &model;
  out->config_ = c;
  return Status::Ok();
}

ArrivalCheck::Report ArrivalCheck::Check(const Vector6d& q_set, const Vector6d& q_meas) const {
  Report r;
  if (model_ == nullptr || !q_set.allFinite() || !q_meas.allFinite()) {
    r.tcp_error_m = INFINITY;
    r.joint_error_rad = INFINITY;
    return r;
  }
  const Vector6d e = (q_meas - q_set).cwiseAbs();
  r.joint_error_rad = e.maxCoeff(&r.joint);
  r.settled = r.joint_error_rad < config_.settled_rad;
  Eigen::Isometry3d T_set, T_meas;
  if (!model_->Forward(q_set, &T_set).ok() || !model_->Forward(q_meas, &T_meas).ok()) {
    r.tcp_error_m = INFINITY;
    return r;
  }
  r.tcp_error_m = (T_meas.translation() - T_set.translation()).norm();
  r.ok = r.settled || (r.tcp_error_m <= config_.max_tcp_error_m && r.joint_error_rad <= config_.max_joint_error_rad);
  return r;
}

std::string ArrivalCheck::Describe(const Report& r, double waited_s) const {
  char b[240];
  std::snprintf(b, sizeof(b),
                "the arm is not at the final set-point after %.2f s: TCP %.1f mm off (limit %.1f mm), joint%d %.3f rad "
                "off (limit %.3f rad)",
                waited_s, r.tcp_error_m * 1e3, config_.max_tcp_error_m * 1e3, r.joint + 1, r.joint_error_rad,
                config_.max_joint_error_rad);
  return b;
}

}  // namespace pathformer
