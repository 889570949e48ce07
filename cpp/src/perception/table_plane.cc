#include "pathformer/perception/table_plane.h"

#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

namespace pathformer {
namespace {

constexpr double kPi = 3.14159265358979323846;

// xorshift32: a tiny deterministic generator (hypotheses must repeat exactly per seed).
struct XorShift {
  std::uint32_t s;
  std::uint32_t Next() {
    s ^= s << 13;
    s ^= s >> 17;
    s ^= s << 5;
    return s;
  }
};

}  // namespace

TablePlaneFitter::TablePlaneFitter(const Config& config) : config_(config) {}

Status TablePlaneFitter::ValidateConfig(const Config& c) {
  if (c.iterations < 1 || c.max_points < 3 || c.min_points < 3) {
    return InvalidArgument("table plane: iterations >= 1, max_points >= 3, min_points >= 3");
  }
  if (!(c.inlier_threshold_m > 0.0) || !(c.max_tilt_deg > 0.0 && c.max_tilt_deg < 90.0) ||
      !(c.min_inlier_fraction > 0.0 && c.min_inlier_fraction <= 1.0)) {
    return InvalidArgument("table plane: inlier_threshold_m > 0, max_tilt_deg in (0, 90), min_inlier_fraction in (0, 1]");
  }
  return Status::Ok();
}

Status TablePlaneFitter::Fit(const std::vector<Eigen::Vector3f>& points, TablePlane* out) {
  if (out == nullptr) return InvalidArgument("table plane: null output");
  *out = TablePlane();
  const Status cs = ValidateConfig(config_);
  if (!cs.ok()) return cs;
  // Even subsample of the finite points.
  sample_.clear();
  const size_t n = points.size();
  const size_t step = n > static_cast<size_t>(config_.max_points) ? n / config_.max_points : 1;
  for (size_t i = 0; i < n; i += step) {
    if (points[i].allFinite()) sample_.push_back(points[i]);
  }
  const int m = static_cast<int>(sample_.size());
  out->num_points = m;
  if (m < config_.min_points) {
    return NotFound("table plane: " + std::to_string(m) + " usable points, need " + std::to_string(config_.min_points));
  }
  const double cos_tilt = std::cos(config_.max_tilt_deg * kPi / 180.0);
  const double thr = config_.inlier_threshold_m;
  XorShift rng{config_.seed * 2654435761u + 12345u};
  int best_count = -1;
  Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
  double best_d = 0.0;
  for (int it = 0; it < config_.iterations; ++it) {
    const Eigen::Vector3d a = sample_[rng.Next() % m].cast<double>();
    const Eigen::Vector3d b = sample_[rng.Next() % m].cast<double>();
    const Eigen::Vector3d c = sample_[rng.Next() % m].cast<double>();
    Eigen::Vector3d nrm = (b - a).cross(c - a);
    const double len = nrm.norm();
    if (len < 1e-9) continue;
    nrm /= len;
    if (nrm.z() < 0.0) nrm = -nrm;
    if (nrm.z() < cos_tilt) continue;  // not a table-like plane
    const double d = -nrm.dot(a);
    int count = 0;
    for (const Eigen::Vector3f& p : sample_) {
      const double h = nrm.x() * p.x() + nrm.y() * p.y() + nrm.z() * p.z() + d;
      count += std::abs(h) < thr;
    }
    // Ties go to the lower plane: the table is under the objects, never above them.
    if (count > best_count || (count == best_count && d > best_d)) {
      best_count = count;
      best_n = nrm;
      best_d = d;
    }
  }
  if (best_count < config_.min_inlier_fraction * m) {
    return NotFound("table plane: no horizontal plane holds " + std::to_string(config_.min_inlier_fraction * 100.0) +
                    " % of " + std::to_string(m) + " points (best " + std::to_string(std::max(best_count, 0)) + ")");
  }
  // Least-squares refit on the inliers: the normal is the covariance's smallest eigenvector.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int k = 0;
  for (const Eigen::Vector3f& p : sample_) {
    const Eigen::Vector3d q = p.cast<double>();
    if (std::abs(best_n.dot(q) + best_d) < thr) {
      mean += q;
      ++k;
    }
  }
  mean /= k;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3f& p : sample_) {
    const Eigen::Vector3d q = p.cast<double>();
    if (std::abs(best_n.dot(q) + best_d) < thr) cov += (q - mean) * (q - mean).transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Vector3d nrm = es.eigenvectors().col(0).normalized();
  if (nrm.z() < 0.0) nrm = -nrm;
  if (nrm.z() < cos_tilt) nrm = best_n;  // degenerate inlier set: keep the hypothesis
  const double d = -nrm.dot(mean);
  double ss = 0.0;
  int inl = 0;
  for (const Eigen::Vector3f& p : sample_) {
    const double h = nrm.dot(p.cast<double>()) + d;
    if (std::abs(h) < thr) {
      ss += h * h;
      ++inl;
    }
  }
  out->normal_base = nrm;
  out->offset_m = d;
  out->num_inliers = inl;
  out->rms_residual_m = inl > 0 ? std::sqrt(ss / inl) : 0.0;
  out->tilt_deg = std::acos(std::min(1.0, nrm.z())) * 180.0 / kPi;
  return Status::Ok();
}

}  // namespace pathformer
