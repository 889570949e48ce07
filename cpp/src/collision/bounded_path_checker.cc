#include "pathformer/collision/bounded_path_checker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace pathformer {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

const char* KindName(CollisionReport::Kind kind) {
  switch (kind) {
    case CollisionReport::Kind::kTable: return "table";
    case CollisionReport::Kind::kOctree: return "octree";
    case CollisionReport::Kind::kBox: return "box";
    case CollisionReport::Kind::kSelf: return "self";
    default: return "obstacle";
  }
}

// Largest e >= 0 with a e + b e^2 < c (a, b >= 0), the radius certified by one constraint.
double Radius(double a, double b, double c) {
  if (!std::isfinite(c)) return kInf;
  if (b <= 0.0) return a > 0.0 ? c / a : kInf;
  return (-a + std::sqrt(a * a + 4.0 * b * c)) / (2.0 * b);
}

}  // namespace

Status BoundedPathChecker::Create(CollisionChecker* checker, const Config& config,
                                  std::unique_ptr<BoundedPathChecker>* out) {
  if (checker == nullptr || out == nullptr) return InvalidArgument("BoundedPathChecker: null checker or output");
  if (!(config.min_clearance_m > 0.0) || !std::isfinite(config.min_clearance_m))
    return InvalidArgument("BoundedPathChecker: min_clearance_m must be > 0 and finite");
  if (config.bisection_steps < 1 || config.bisection_steps > 60)
    return InvalidArgument("BoundedPathChecker: bisection_steps must be in [1, 60]");
  if (config.max_checks < 1) return InvalidArgument("BoundedPathChecker: max_checks must be >= 1");
  out->reset(new BoundedPathChecker(checker, config));
  return Status::Ok();
}

BoundedPathChecker::BoundedPathChecker(CollisionChecker* checker, const Config& config)
    : checker_(checker), config_(config) {
  const CollisionChecker::Config& cc = checker->config();
  // Every shape is bounded as inflated by the largest padding any check applies to it.
  bound_ = SweptMotionBound(checker->kinematics(), checker->shape_links(), checker->shape_geometry(),
                            std::max(cc.padding_m, cc.self_padding_m));
  const std::size_t n = static_cast<std::size_t>(bound_.num_shapes());
  anchor_levers_.setZero(bound_.num_shapes(), LinkKinematics::kNumJoints);
  shape_bound_m_.assign(n, 0.0);
  clearance_.env_m.reserve(n);
  clearance_.table_m.reserve(n);
  clearance_.env_kind.reserve(n);
  clearance_.self_pair_m.reserve(checker->self_pair_shapes().size());
}

bool BoundedPathChecker::SetAnchor(const Vector6d& q, PathReport* r) {
  ++r->num_configurations_checked;
  if (!checker_->ClearanceAt(q, &clearance_, &r->collision)) return false;
  bound_.AnchorLevers(checker_->last_link_poses(), &anchor_levers_);
  anchor_ = q;
  const int n = bound_.num_shapes();
  const auto& pairs = checker_->self_pair_shapes();
  // The smallest clearance of a shape that can move, and the radius every constraint certifies.
  double min_c = kInf;
  int min_shape = -1;
  CollisionReport::Kind min_kind = CollisionReport::Kind::kNone;
  inf_radius_rad_ = kInf;
  auto consider = [&](double c, int shape, CollisionReport::Kind kind) {
    if (c < min_c) {
      min_c = c;
      min_shape = shape;
      min_kind = kind;
    }
  };
  std::vector<double>& a = shape_bound_m_;  // reused: sum_j D(s, j) per shape
  for (int s = 0; s < n; ++s) {
    a[s] = anchor_levers_.row(s).sum();
    if (a[s] <= 0.0) continue;  // nothing moves it
    consider(clearance_.env_m[s], s, clearance_.env_kind[s]);
    consider(clearance_.table_m[s], s, CollisionReport::Kind::kTable);
    const double c = std::min(clearance_.env_m[s], clearance_.table_m[s]);
    inf_radius_rad_ = std::min(inf_radius_rad_, std::max(Radius(a[s], bound_.QuadraticCoefficient(s), c),
                                                         Radius(bound_.lever_row(s).sum(), 0.0, c)));
  }
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const int sa = pairs[p].first, sb = pairs[p].second;
    if (a[sa] + a[sb] <= 0.0) continue;
    consider(clearance_.self_pair_m[p], sa, CollisionReport::Kind::kSelf);
    const double c = clearance_.self_pair_m[p];
    inf_radius_rad_ = std::min(
        inf_radius_rad_,
        std::max(Radius(a[sa] + a[sb], bound_.QuadraticCoefficient(sa) + bound_.QuadraticCoefficient(sb), c),
                 Radius(bound_.lever_row(sa).sum() + bound_.lever_row(sb).sum(), 0.0, c)));
  }
  if (min_shape >= 0 && min_c < config_.min_clearance_m) {
    // Free, but too close to something to certify any motion around it.
    CollisionReport& c = r->collision;
    c = CollisionReport();
    c.in_collision = true;
    c.kind = min_kind;
    c.link = checker_->kinematics().links()[checker_->shape_links()[min_shape]].name;
    std::ostringstream other;
    other << KindName(min_kind) << " (clearance bound " << min_c << " m < min_clearance_m: not certified)";
    c.other = other.str();
    ++uncertified_paths_;
    return false;
  }
  return true;
}

bool BoundedPathChecker::Certified(const Vector6d& e) {
  if (e.maxCoeff() < inf_radius_rad_) return true;
  const int n = bound_.num_shapes();
  for (int s = 0; s < n; ++s) {
    double all = 0.0, vertical = 0.0;
    bound_.Displacements(s, anchor_levers_, e, &all, &vertical);
    if (all >= clearance_.env_m[s] || vertical >= clearance_.table_m[s]) return false;
    shape_bound_m_[s] = all;
  }
  const auto& pairs = checker_->self_pair_shapes();
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    if (shape_bound_m_[pairs[p].first] + shape_bound_m_[pairs[p].second] >= clearance_.self_pair_m[p]) return false;
  }
  return true;
}

Status BoundedPathChecker::CheckSampledPath(const std::vector<Vector6d>& q, PathReport* report) {
  PathReport local;
  PathReport& r = report != nullptr ? *report : local;
  r = PathReport();
  if (q.empty()) return InvalidArgument("CheckSampledPath: empty path");
  for (std::size_t k = 0; k < q.size(); ++k) {
    if (!q[k].allFinite()) return InvalidArgument("CheckSampledPath: sample " + std::to_string(k) + " is not finite");
  }
  auto fail = [&](std::size_t sample, const Vector6d& at) {
    r.collision_free = false;
    r.segment_index = static_cast<int>(sample);
    r.segment_fraction = 0.0;
    r.q_collision = at;
    std::ostringstream msg;
    msg << "sample " << sample << ": " << r.collision.ToString();
    return CollisionError(msg.str());
  };
  auto uncertified = [&](std::size_t sample, const char* why) {
    r.collision = CollisionReport();
    r.collision.in_collision = true;
    r.collision.other = why;
    ++uncertified_paths_;
    return fail(sample, anchor_);
  };
  if (!SetAnchor(q[0], &r)) return fail(0, q[0]);
  // Invariant: the polyline up to the anchor is certified; the anchor lies on the piece
  // [q[k], q[k + 1]] (or is q[k]); e is the envelope of |q - anchor| over the polyline from the
  // anchor up to q[m - 1], all certified.
  std::size_t k = 0;
  const std::size_t n = q.size();
  Vector6d e = Vector6d::Zero();
  while (true) {
    std::size_t m = k + 1;
    for (; m < n; ++m) {
      const Vector6d next = e.cwiseMax((q[m] - anchor_).cwiseAbs());
      if (!Certified(next)) break;
      e = next;
    }
    if (m >= n) break;
    // The piece from p (the anchor, or the last certified sample) to q[m] leaves the certified
    // set: place the next anchor on it, as far as the envelope stays certified.
    const Vector6d p = m == k + 1 ? anchor_ : q[m - 1];
    const Vector6d delta = q[m] - p;
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < config_.bisection_steps; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (Certified(e.cwiseMax((p + mid * delta - anchor_).cwiseAbs()))) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    if (lo == 0.0 && m == k + 1) return uncertified(k, "no certified step (clearance below the bisection resolution)");
    k = m - 1;
    if (r.num_configurations_checked >= config_.max_checks) return uncertified(k, "more than max_checks configurations");
    const Vector6d next = p + lo * delta;
    if (!SetAnchor(next, &r)) return fail(k, next);
    e.setZero();
  }
  r.collision = CollisionReport();
  return Status::Ok();
}

}  // namespace pathformer
