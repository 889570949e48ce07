#include "pathformer/kinematics/ik_solver.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Cholesky>

namespace pathformer {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kDof = RobotModel::kDof;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(),  //
      v.z(), 0.0, -v.x(),   //
      -v.y(), v.x(), 0.0;
  return S;
}

double Clamp(double v, double lo, double hi) { return std::min(hi, std::max(lo, v)); }

// See Config::stall_iterations.
constexpr double kStallFraction = 1e-3;
constexpr double kMaxLambda = 1e10;

}  // namespace

IkSolver::IkSolver(const RobotModel& model, const Config& config) : model_(model), config_(config) {
  config_.max_iterations = std::max(1, config_.max_iterations);
  config_.restarts = std::max(0, config_.restarts);
  config_.stall_iterations = std::max(0, config_.stall_iterations);
  config_.pos_tol_m = std::max(0.0, config_.pos_tol_m);
  config_.angle_tol_rad = std::max(0.0, config_.angle_tol_rad);
  // The accept tolerances are never tighter than the targets.
  config_.accept_pos_tol_m = std::max(config_.pos_tol_m, config_.accept_pos_tol_m);
  config_.accept_angle_tol_rad = std::max(config_.angle_tol_rad, config_.accept_angle_tol_rad);
  config_.limit_margin_rad = std::max(0.0, config_.limit_margin_rad);
  if (!(config_.rotation_weight_m > 0.0)) config_.rotation_weight_m = 0.2;
  if (!(config_.initial_damping > 0.0)) config_.initial_damping = 1e-3;
  if (!(config_.max_step_rad > 0.0)) config_.max_step_rad = 0.5;
  for (int i = 0; i < kDof; ++i) {
    lo_rad_[i] = model_.lower_rad()[i] + config_.limit_margin_rad;
    hi_rad_[i] = model_.upper_rad()[i] - config_.limit_margin_rad;
    if (lo_rad_[i] > hi_rad_[i]) lo_rad_[i] = hi_rad_[i] = 0.5 * (lo_rad_[i] + hi_rad_[i]);
    sample_lo_rad_[i] = std::max(lo_rad_[i], -kPi);
    sample_hi_rad_[i] = std::min(hi_rad_[i], kPi);
    if (sample_lo_rad_[i] > sample_hi_rad_[i]) sample_lo_rad_[i] = sample_hi_rad_[i] = lo_rad_[i];
  }
}

double IkSolver::NextUniform() {
  // splitmix64: tiny, fast, identical on every platform (unlike std:: distributions).
  uint64_t z = (rng_state_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);
}

Status IkSolver::SolveToolDown(const Eigen::Vector3d& p_base_tcp, const JointVector& q_seed,
                               JointVector* q_out, Report* report) {
  return Solve(Task::kToolDownFreeYaw, p_base_tcp, ToolDownRotation(0.0), q_seed, q_out, report);
}

Status IkSolver::SolveToolDownYaw(const Eigen::Vector3d& p_base_tcp, double yaw_rad,
                                  const JointVector& q_seed, JointVector* q_out, Report* report) {
  if (!std::isfinite(yaw_rad)) return InvalidArgument("IK: non-finite yaw");
  return Solve(Task::kFullPose, p_base_tcp, ToolDownRotation(yaw_rad), q_seed, q_out, report);
}

Status IkSolver::SolvePose(const Eigen::Isometry3d& T_base_tcp, const JointVector& q_seed,
                           JointVector* q_out, Report* report) {
  const Eigen::Matrix3d R = T_base_tcp.linear();
  if (!R.allFinite()) return InvalidArgument("IK: non-finite target rotation");
  if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || R.determinant() < 0.0) {
    return InvalidArgument("IK: target rotation is not a rotation matrix");
  }
  return Solve(Task::kFullPose, T_base_tcp.translation(), R, q_seed, q_out, report);
}

Status IkSolver::Solve(Task task, const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target,
                       const JointVector& q_seed, JointVector* q_out, Report* report) {
  if (q_out == nullptr) return InvalidArgument("IK: output is null");
  if (!model_.loaded()) return FailedPrecondition("IK: robot model not loaded");
  if (!p_target.allFinite()) return InvalidArgument("IK: non-finite target position");
  if (!q_seed.allFinite()) return InvalidArgument("IK: non-finite seed joint state");

  rng_state_ = static_cast<uint64_t>(config_.seed) * 0xD1B54A32D192ED03ULL + 1;
  Report local;
  // Best attempt so far, scored by its errors relative to the accept tolerances (< 1: acceptable).
  double best_score = std::numeric_limits<double>::infinity();
  double best_pos = best_score, best_ang = best_score;
  JointVector q, q_best = JointVector::Zero();
  const bool far = (p_target - model_.reach_centre_base()).norm() >
                   model_.max_reach_m() + config_.accept_pos_tol_m;
  const int attempts = far ? 0 : 1 + config_.restarts;
  for (int a = 0; a < attempts; ++a) {
    if (a == 0) {
      for (int i = 0; i < kDof; ++i) q[i] = Clamp(q_seed[i], lo_rad_[i], hi_rad_[i]);
    } else {
      for (int i = 0; i < kDof; ++i) {
        q[i] = sample_lo_rad_[i] + (sample_hi_rad_[i] - sample_lo_rad_[i]) * NextUniform();
      }
    }
    int iterations = 0;
    double pos_err = 0.0, ang_err = 0.0;
    const bool met = Attempt(task, p_target, R_target, &q, &iterations, &pos_err, &ang_err);
    local.attempts = a + 1;
    local.iterations += iterations;
    if (met) {
      local.met_targets = true;
      local.pos_err_m = pos_err;
      local.angle_err_rad = ang_err;
      if (report != nullptr) *report = local;
      *q_out = q;
      return Status::Ok();
    }
    const double score = std::max(pos_err / std::max(config_.accept_pos_tol_m, 1e-12),
                                  ang_err / std::max(config_.accept_angle_tol_rad, 1e-12));
    if (score < best_score) {
      best_score = score;
      best_pos = pos_err;
      best_ang = ang_err;
      q_best = q;
    }
  }
  local.pos_err_m = best_pos;
  local.angle_err_rad = best_ang;
  if (report != nullptr) *report = local;
  if (best_pos < config_.accept_pos_tol_m && best_ang < config_.accept_angle_tol_rad) {
    *q_out = q_best;
    return Status::Ok();
  }
  char msg[256];
  if (far) {
    std::snprintf(msg, sizeof(msg),
                  "IK: target (%.4f, %.4f, %.4f) m is beyond the arm's reach (%.3f m)",
                  p_target.x(), p_target.y(), p_target.z(), model_.max_reach_m());
  } else {
    std::snprintf(msg, sizeof(msg),
                  "IK: no solution within joint limits for TCP at (%.4f, %.4f, %.4f) m %s after "
                  "%d attempts (best: %.2f mm, %.3f deg)",
                  p_target.x(), p_target.y(), p_target.z(),
                  task == Task::kToolDownFreeYaw ? "tool down" : "with the given orientation",
                  attempts, best_pos * 1e3, best_ang * 180.0 / kPi);
  }
  return NoSolution(msg);
}

void IkSolver::Residual(Task task, const Eigen::Vector3d& p_target,
                        const Eigen::Matrix3d& R_target, const Eigen::Isometry3d& T,
                        const RobotModel::Jacobian& J, Vector6d* e, RobotModel::Jacobian* Je,
                        double* pos_err_m, double* angle_err_rad) const {
  const double w = config_.rotation_weight_m;
  const Eigen::Vector3d e_p = p_target - T.translation();
  e->head<3>() = e_p;
  Je->topRows<3>() = J.topRows<3>();
  *pos_err_m = e_p.norm();
  if (task == Task::kToolDownFreeYaw) {
    // Only the tool axis matters: residual z_target - z, dz/dq_i = w_i x z = -[z]x w_i. Rotation
    // about z itself does not change the residual, so yaw is left to the damping (stays near
    // the seed's).
    const Eigen::Vector3d z = T.linear().col(2);
    const Eigen::Vector3d z_target = R_target.col(2);
    e->tail<3>() = w * (z_target - z);
    Je->bottomRows<3>() = (-w) * Skew(z) * J.bottomRows<3>();
    *angle_err_rad = std::atan2(z.cross(z_target).norm(), z.dot(z_target));
  } else {
    const Eigen::AngleAxisd aa(R_target * T.linear().transpose());
    e->tail<3>() = (w * aa.angle()) * aa.axis();
    Je->bottomRows<3>() = w * J.bottomRows<3>();
    *angle_err_rad = std::abs(aa.angle());
  }
}

bool IkSolver::Attempt(Task task, const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target,
                       JointVector* q_io, int* iterations, double* pos_err_m,
                       double* angle_err_rad) const {
  JointVector& q = *q_io;
  Eigen::Isometry3d T;
  RobotModel::Jacobian J, Je, Je_try;
  Vector6d e, e_try;
  double pos = 0.0, ang = 0.0, pos_try = 0.0, ang_try = 0.0;
  model_.ForwardWithJacobian(q, &T, &J);
  Residual(task, p_target, R_target, T, J, &e, &Je, &pos, &ang);
  double cost = e.squaredNorm();
  // LM damping, relative to the largest diagonal entry of Je^T Je (scale-free across targets).
  double lambda = config_.initial_damping;
  int stall = 0;
  int it = 0;
  bool converged = false;
  for (; it < config_.max_iterations; ++it) {
    if (pos < config_.pos_tol_m && ang < config_.angle_tol_rad) {
      converged = true;
      break;
    }
    const Matrix6d A = Je.transpose() * Je;
    const double scale = std::max(A.diagonal().maxCoeff(), 1e-12);
    // Box-constrained damped Gauss-Newton step: joints the step would push past a bound are
    // put on the bound and removed from the system, which is re-solved for the rest.
    JointVector dq = JointVector::Zero();
    bool fixed[kDof] = {false, false, false, false, false, false};
    for (int pass = 0; pass <= kDof; ++pass) {
      Matrix6d M = A;
      Vector6d r = e;
      for (int i = 0; i < kDof; ++i) {
        if (fixed[i]) r -= Je.col(i) * dq[i];
      }
      Vector6d g = Je.transpose() * r;
      for (int i = 0; i < kDof; ++i) {
        M(i, i) += lambda * scale;
        if (fixed[i]) {
          M.row(i).setZero();
          M.col(i).setZero();
          M(i, i) = 1.0;
          g[i] = 0.0;
        }
      }
      const Vector6d step = M.ldlt().solve(g);
      bool changed = false;
      for (int i = 0; i < kDof; ++i) {
        if (fixed[i]) continue;
        const double target = q[i] + step[i];
        if (target < lo_rad_[i] || target > hi_rad_[i]) {
          dq[i] = Clamp(target, lo_rad_[i], hi_rad_[i]) - q[i];
          fixed[i] = true;
          changed = true;
        } else {
          dq[i] = step[i];
        }
      }
      if (!changed) break;
    }
    const double max_abs = dq.cwiseAbs().maxCoeff();
    if (max_abs > config_.max_step_rad) dq *= config_.max_step_rad / max_abs;
    JointVector q_try;
    for (int i = 0; i < kDof; ++i) q_try[i] = Clamp(q[i] + dq[i], lo_rad_[i], hi_rad_[i]);
    model_.ForwardWithJacobian(q_try, &T, &J);
    Residual(task, p_target, R_target, T, J, &e_try, &Je_try, &pos_try, &ang_try);
    const double cost_try = e_try.squaredNorm();
    stall = (cost_try > (1.0 - kStallFraction) * cost) ? stall + 1 : 0;
    if (cost_try < cost) {
      q = q_try;
      e = e_try;
      Je = Je_try;
      pos = pos_try;
      ang = ang_try;
      cost = cost_try;
      lambda = std::max(lambda * 0.3, 1e-9);
    } else {
      lambda *= 5.0;
    }
    const bool stalled = config_.stall_iterations > 0 && stall >= config_.stall_iterations;
    if (stalled || lambda > kMaxLambda) {
      ++it;
      break;
    }
  }
  if (!converged) converged = pos < config_.pos_tol_m && ang < config_.angle_tol_rad;
  *iterations = it;
  *pos_err_m = pos;
  *angle_err_rad = ang;
  return converged;
}

}  // namespace pathformer
