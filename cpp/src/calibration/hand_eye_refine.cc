#include "pathformer/calibration/hand_eye_refine.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace pathformer {
namespace {

using Vector12 = Eigen::Matrix<double, 12, 1>;

// T * (rotation exp(w), translation v): a local chart around T.
Eigen::Isometry3d Perturb(const Eigen::Isometry3d& T, const Eigen::Vector3d& w, const Eigen::Vector3d& v) {
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  const double angle = w.norm();
  if (angle > 0.0) D.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  D.translation() = v;
  return T * D;
}

// Pinhole with OpenCV's 5-coefficient distortion; returns false behind the camera.
bool Project(const PinholeCamera& k, const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv) {
  if (p_cam.z() <= 1e-9) return false;
  const double x = p_cam.x() / p_cam.z(), y = p_cam.y() / p_cam.z();
  const double r2 = x * x + y * y;
  const double k1 = k.distortion[0], k2 = k.distortion[1], p1 = k.distortion[2], p2 = k.distortion[3],
               k3 = k.distortion[4];
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  *uv = Eigen::Vector2d(k.fx * xd + k.cx, k.fy * yd + k.cy);
  return true;
}

class Problem {
 public:
  Problem(const std::vector<RefineProblemView>& views, const CharucoTarget& target, const PinholeCamera& k)
      : views_(views), k_(k) {
    for (const RefineProblemView& v : views_) {
      for (int id : v.board->corner_ids) corners_.push_back(target.Corner(id));
      n_residuals_ += 2 * static_cast<int>(v.board->corner_ids.size());
    }
  }
  int n_residuals() const { return n_residuals_; }

  // Residuals (pixels) at X * d(x), Y * d(y); a point behind the camera costs a large constant.
  void Evaluate(const Eigen::Isometry3d& X, const Eigen::Isometry3d& Y, const Vector12& d,
                Eigen::VectorXd* r) const {
    const Eigen::Isometry3d Xd = Perturb(X, d.segment<3>(0), d.segment<3>(3));
    const Eigen::Isometry3d Yd = Perturb(Y, d.segment<3>(6), d.segment<3>(9));
    const Eigen::Isometry3d Xinv = Xd.inverse();
    r->resize(n_residuals_);
    int row = 0;
    std::size_t c = 0;
    for (const RefineProblemView& v : views_) {
      const Eigen::Isometry3d C = Xinv * v.B * Yd;
      for (std::size_t i = 0; i < v.board->corner_ids.size(); ++i, ++c) {
        Eigen::Vector2d uv;
        if (Project(k_, C * corners_[c], &uv)) {
          (*r)(row) = uv.x() - v.board->pixels[i].x;
          (*r)(row + 1) = uv.y() - v.board->pixels[i].y;
        } else {
          (*r)(row) = (*r)(row + 1) = 1e4;
        }
        row += 2;
      }
    }
  }

 private:
  const std::vector<RefineProblemView>& views_;
  const PinholeCamera& k_;
  std::vector<Eigen::Vector3d> corners_;
  int n_residuals_ = 0;
};

}  // namespace

Status RefineHandEye(const std::vector<RefineProblemView>& views, const CharucoTarget& target,
                     const PinholeCamera& intrinsics, const RefineConfig& cfg, Eigen::Isometry3d* X,
                     Eigen::Isometry3d* Y, int* iterations_used) {
  if (X == nullptr || Y == nullptr) return InvalidArgument("RefineHandEye: null output");
  if (views.empty()) return InvalidArgument("RefineHandEye: no views");
  for (const RefineProblemView& v : views) {
    if (v.board == nullptr || v.board->corner_ids.size() != v.board->pixels.size()) {
      return InvalidArgument("RefineHandEye: a view without a consistent board observation");
    }
  }
  const Problem problem(views, target, intrinsics);
  if (problem.n_residuals() < 12) return InvalidArgument("RefineHandEye: fewer residuals than parameters");

  Eigen::VectorXd r, r_plus, r_minus, r_try;
  Eigen::MatrixXd J(problem.n_residuals(), 12);
  const Vector12 zero = Vector12::Zero();
  problem.Evaluate(*X, *Y, zero, &r);
  double cost = r.squaredNorm();
  double lambda = 1e-3;
  int it = 0;
  for (; it < cfg.max_iterations; ++it) {
    for (int p = 0; p < 12; ++p) {
      Vector12 d = zero;
      d(p) = cfg.jacobian_step;
      problem.Evaluate(*X, *Y, d, &r_plus);
      d(p) = -cfg.jacobian_step;
      problem.Evaluate(*X, *Y, d, &r_minus);
      J.col(p) = (r_plus - r_minus) / (2.0 * cfg.jacobian_step);
    }
    const Eigen::Matrix<double, 12, 12> JtJ = J.transpose() * J;
    const Vector12 Jtr = J.transpose() * r;
    bool improved = false;
    Vector12 step = zero;
    for (int attempt = 0; attempt < 10 && !improved; ++attempt) {
      Eigen::Matrix<double, 12, 12> A = JtJ;
      for (int p = 0; p < 12; ++p) A(p, p) += lambda * (JtJ(p, p) + 1e-12);
      step = -A.ldlt().solve(Jtr);
      if (!step.allFinite()) break;
      problem.Evaluate(*X, *Y, step, &r_try);
      const double c_try = r_try.squaredNorm();
      if (c_try < cost) {
        *X = Perturb(*X, step.segment<3>(0), step.segment<3>(3));
        *Y = Perturb(*Y, step.segment<3>(6), step.segment<3>(9));
        r = r_try;
        cost = c_try;
        lambda = std::max(lambda * 0.1, 1e-12);
        improved = true;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved || step.norm() < cfg.step_tolerance) break;
  }
  // Re-orthonormalise (the increments are exact rotations, this only removes rounding).
  X->linear() = Eigen::Quaterniond(X->linear()).normalized().toRotationMatrix();
  Y->linear() = Eigen::Quaterniond(Y->linear()).normalized().toRotationMatrix();
  if (iterations_used != nullptr) *iterations_used = it;
  return Status::Ok();
}

}  // namespace pathformer
