#include "pathformer/kinematics/workspace_mask.h"

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <utility>

namespace pathformer {

std::vector<RobotModel::JointVector> WorkspaceMask::Config::DefaultSeeds() {
  // pathformer.robot.TOOL_DOWN_SEEDS: elbow-up configurations spanning near/far and low/high
  // targets; the first is the arm's zero pose (tool down).
  const double face = std::numeric_limits<double>::quiet_NaN();
  std::vector<RobotModel::JointVector> seeds(4);
  seeds[0] << face, 0.0, 0.0, 0.0, 0.0, 0.0;
  seeds[1] << face, 0.6, 1.2, 0.0, 0.6, 0.0;
  seeds[2] << face, 1.0, 2.0, 0.0, 1.0, 0.0;
  seeds[3] << face, 0.3, 0.3, 3.14159, 0.0, 0.0;
  return seeds;
}

bool WorkspaceMask::Reachable(const RobotModel& model, const Eigen::Vector3d& p_base_tcp,
                              const Config& config, RobotModel::JointVector* q_out) {
  using JointVector = RobotModel::JointVector;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  const JointVector lo = model.lower_rad().array() + config.limit_margin_rad;
  const JointVector hi = model.upper_rad().array() - config.limit_margin_rad;
  const Eigen::Vector3d z_target(0.0, 0.0, -1.0);
  const Matrix6d damping2 = (config.damping * config.damping) * Matrix6d::Identity();
  Eigen::Isometry3d T;
  RobotModel::Jacobian J;
  for (const JointVector& seed : config.seeds) {
    JointVector q = seed;
    if (std::isnan(q[0])) q[0] = std::atan2(p_base_tcp.y(), p_base_tcp.x());
    q = q.cwiseMax(lo).cwiseMin(hi);
    for (int it = 0; it < config.iterations; ++it) {
      model.ForwardWithJacobian(q, &T, &J);
      Vector6d e;
      e.head<3>() = p_base_tcp - T.translation();
      e.tail<3>() = T.linear().col(2).cross(z_target);
      // Converged far inside the tolerances: the remaining steps are at most
      // |e| / (2 damping) ~ 1e-5 rad each and cannot take the pose out of them, so stopping here
      // gives the same verdict as running all iterations (robot.py does not stop early).
      if (e.head<3>().norm() < 1e-3 * config.pos_tol_m &&
          e.tail<3>().norm() < 1e-3 * config.angle_tol_rad) {
        break;
      }
      // Undamped rows as in robot.py: the angular rows are the full joint axes, so the step
      // also keeps the yaw rate small.
      const Matrix6d JJt = J * J.transpose() + damping2;
      JointVector dq = J.transpose() * JJt.partialPivLu().solve(e);
      dq = dq.cwiseMax(-config.max_step_rad).cwiseMin(config.max_step_rad);
      q = (q + dq).cwiseMax(lo).cwiseMin(hi);
    }
    model.ForwardWithJacobian(q, &T, nullptr);
    const double pos_err = (T.translation() - p_base_tcp).norm();
    const double ang_err = std::acos(std::max(-1.0, std::min(1.0, -T.linear()(2, 2))));
    if (pos_err < config.pos_tol_m && ang_err < config.angle_tol_rad) {
      if (q_out != nullptr) *q_out = q;
      return true;
    }
  }
  return false;
}

Status WorkspaceMask::Compute(const RobotModel& model, const LatticeSpec& spec,
                              const Config& config, WorkspaceMask* out) {
  if (out == nullptr) return InvalidArgument("WorkspaceMask::Compute: out is null");
  if (!model.loaded()) return FailedPrecondition("WorkspaceMask::Compute: robot model not loaded");
  if (!(spec.resolution_m > 0.0) || spec.sx() <= 0 || spec.sy() <= 0 || spec.sz() <= 0) {
    return InvalidArgument("WorkspaceMask::Compute: empty lattice spec");
  }
  if (config.seeds.empty() || config.iterations < 0) {
    return InvalidArgument("WorkspaceMask::Compute: no IK seeds or negative iterations");
  }
  std::vector<uint8_t> flat(static_cast<size_t>(spec.num_cells()), 0);
  const double reach_m = model.max_reach_m() + config.pos_tol_m;
  int count = 0;
  for (int f = 0; f < spec.num_cells(); ++f) {
    const Cell c = spec.unflat(f);
    const Eigen::Vector3d p_base(spec.resolution_m * c[0], spec.resolution_m * c[1],
                                 spec.resolution_m * c[2]);
    // sqrt(x^2 + y^2) rather than hypot: bit-identical to numpy's norm on the cells exactly on
    // the keep-out circle.
    const double r_xy = std::sqrt(p_base.x() * p_base.x() + p_base.y() * p_base.y());
    if (r_xy < config.keepout_radius_m) continue;
    if ((p_base - model.reach_centre_base()).norm() > reach_m) continue;
    if (Reachable(model, p_base, config)) {
      flat[f] = 1;
      ++count;
    }
  }
  out->spec_ = spec;
  out->flat_ = std::move(flat);
  out->count_ = count;
  return Status::Ok();
}

Status WorkspaceMask::FromBytes(const LatticeSpec& spec, std::vector<uint8_t> flat,
                                WorkspaceMask* out) {
  if (out == nullptr) return InvalidArgument("WorkspaceMask::FromBytes: out is null");
  if (spec.sx() <= 0 || spec.sy() <= 0 || spec.sz() <= 0) {
    return InvalidArgument("WorkspaceMask::FromBytes: empty lattice spec");
  }
  if (flat.size() != static_cast<size_t>(spec.num_cells())) {
    return InvalidArgument("Omega mask has " + std::to_string(flat.size()) +
                           " bytes, lattice has " +
                           std::to_string(spec.num_cells()) + " cells");
  }
  int count = 0;
  for (uint8_t b : flat) {
    if (b > 1) return InvalidArgument("Omega mask bytes must be 0 or 1");
    count += b;
  }
  out->spec_ = spec;
  out->flat_ = std::move(flat);
  out->count_ = count;
  return Status::Ok();
}

Status WorkspaceMask::LoadRaw(const std::string& path, const LatticeSpec& spec,
                              WorkspaceMask* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("cannot open Omega mask '" + path + "'");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                            std::istreambuf_iterator<char>());
  if (in.bad()) return NotFound("cannot read Omega mask '" + path + "'");
  const Status s = FromBytes(spec, std::move(bytes), out);
  if (!s.ok()) return Status(s.code(), "'" + path + "': " + s.message());
  return s;
}

}  // namespace pathformer
