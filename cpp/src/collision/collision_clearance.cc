// CollisionChecker::ClearanceAt: lower bounds on how far each checked shape is from what it must
// not touch, for the bounded segment check (BoundedPathChecker). Every number here may be too
// small, never too large: a bound that is too large would let a swept motion through an obstacle.
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>

#include "collision_checker_internal.h"

namespace pathformer {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Euclidean distance between two AABBs (0 when they overlap): a lower bound on the distance of
// anything inside them.
double AabbGap(const fcl::AABBd& a, const fcl::AABBd& b) {
  const Eigen::Vector3d gap = (a.min_ - b.max_).cwiseMax(b.min_ - a.max_).cwiseMax(0.0);
  return gap.norm();
}

// A capsule holding the primitive posed at T inflated by pad: segment p0-p1 and radius r.
struct Capsule {
  Eigen::Vector3d p0, p1;
  double r;
};
Capsule Enclose(const LinkShape& shape, const Eigen::Isometry3d& T, double pad) {
  const Eigen::Vector3d c = T.translation();
  switch (shape.type) {
    case LinkShape::Type::kSphere:
      return {c, c, shape.radius_m + pad};
    case LinkShape::Type::kCylinder: {
      const Eigen::Vector3d h = 0.5 * shape.length_m * T.linear().col(2);
      return {c - h, c + h, shape.radius_m + pad};
    }
    case LinkShape::Type::kBox:
    default: {
      const Eigen::Vector3d half = 0.5 * shape.size_m + Eigen::Vector3d::Constant(pad);
      int k = 0;
      half.maxCoeff(&k);
      const Eigen::Vector3d h = half[k] * T.linear().col(k);
      const double cross2 = half.squaredNorm() - half[k] * half[k];
      return {c - h, c + h, std::sqrt(cross2)};
    }
  }
}

// Distance between segments p0-p1 and q0-q1 (closest points by clamped parameters).
double SegmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                       const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kEps = 1e-12;
  double s = 0.0, t = 0.0;
  if (a <= kEps && e <= kEps) return r.norm();
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kEps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

// Distance from segment p0-p1 to the box [lo, hi]: the distance to the box is convex along the
// segment, so a golden-section search finds its minimum; the result is lowered by the search's
// tolerance bound (segment length x the final bracket) so it stays a lower bound.
double SegmentBoxDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& lo,
                          const Eigen::Vector3d& hi) {
  const auto dist = [&](double s) {
    const Eigen::Vector3d p = p0 + s * (p1 - p0);
    return (p - p.cwiseMax(lo).cwiseMin(hi)).norm();
  };
  const double len = (p1 - p0).norm();
  if (len <= 1e-12) return dist(0.0);
  constexpr double kInvPhi = 0.6180339887498949;
  double a = 0.0, b = 1.0;
  double c = b - kInvPhi * (b - a), d = a + kInvPhi * (b - a);
  double fc = dist(c), fd = dist(d);
  for (int it = 0; it < 40; ++it) {
    if (fc < fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - kInvPhi * (b - a);
      fc = dist(c);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + kInvPhi * (b - a);
      fd = dist(d);
    }
  }
  // The minimum lies in [a, b]; the function is 1-Lipschitz in arc length.
  return std::max(0.0, std::min({fc, fd, dist(0.0), dist(1.0)}) - len * (b - a));
}

}  // namespace

double CollisionChecker::FclDistance(const fcl::CollisionObjectd* a, const fcl::CollisionObjectd* b) {
  ++distance_queries_;
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  const double d = fcl::distance(a, b, request, result);
  // Called on pairs already known free; a non-positive or undefined answer certifies nothing.
  if (!std::isfinite(d) || d <= 0.0) return 0.0;
  return std::max(0.0, d - config_.clearance_margin_m);
}

// Lower bound on the distance from the padded shape to the occupied voxels: the largest level of
// a doubling ladder whose inflated slices touch no occupied voxel (the r-neighbourhood of the
// shape lies inside its slice boxes grown by r); below the first level the distance of the
// shape's enclosing capsule to each occupied voxel near it. (FCL's own shape-octree distance is
// not used: it can answer 0 for a shape its collision query finds free, and costs more.)
double CollisionChecker::OctreeClearance(const ShapeSlot& slot) {
  const double r0 = config_.clearance_step_m;
  if (!occ_sums_) return FclDistance(slot.env_object.get(), octree_object_.get());
  constexpr int kLevels = 6;  // r0 .. 32 r0
  if (!SlicesMayTouchOctree(slot, r0)) {
    int lo = 0, hi = kLevels;  // level lo is free; level hi (exclusive) is unknown
    while (hi - lo > 1) {
      const int mid = (lo + hi) / 2;
      if (SlicesMayTouchOctree(slot, r0 * static_cast<double>(1 << mid))) {
        hi = mid;
      } else {
        lo = mid;
      }
    }
    return r0 * static_cast<double>(1 << lo);
  }
  return VoxelClearance(slot, r0);
}

// min(within_m, a lower bound on the distance to the nearest occupied voxel): every occupied
// voxel that the shape's AABB grown by within_m touches (voxels outside it are at least within_m
// away), measured from the shape's enclosing capsule (which holds the padded shape) to the
// voxel's cube, in the map frame where the cubes are axis-aligned.
double CollisionChecker::VoxelClearance(const ShapeSlot& slot, double within_m) {
  const OccupancySums& t = *occ_sums_;
  const fcl::AABBd& box = slot.env_object->getAABB();
  const Eigen::Vector3d lo_base = box.min_ - Eigen::Vector3d::Constant(within_m);
  const Eigen::Vector3d hi_base = box.max_ + Eigen::Vector3d::Constant(within_m);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = -lo;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? hi_base.x() : lo_base.x(), (c & 2) ? hi_base.y() : lo_base.y(),
                                 (c & 4) ? hi_base.z() : lo_base.z());
    const Eigen::Vector3d p = T_map_base_ * corner;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  int a[3], b[3];
  for (int d = 0; d < 3; ++d) {
    a[d] = std::max(0, static_cast<int>(std::floor(lo[d] / t.resolution_m)) - t.origin[d]);
    b[d] = std::min(t.n[d] - 1, static_cast<int>(std::floor(hi[d] / t.resolution_m)) - t.origin[d]);
  }
  const Capsule cap = Enclose(slot.shape, slot.T_base_shape, config_.padding_m);
  const Eigen::Vector3d p0 = T_map_base_ * cap.p0, p1 = T_map_base_ * cap.p1;
  const auto S = [&](int i, int j, int k) { return t.sums[t.At(i, j, k)]; };
  const Eigen::Isometry3d T_base_map = T_map_base_.inverse();
  double best = within_m;
  for (int i = a[0]; i <= b[0]; ++i)
    for (int j = a[1]; j <= b[1]; ++j)
      for (int k = a[2]; k <= b[2]; ++k) {
        const int occupied = S(i + 1, j + 1, k + 1) - S(i, j + 1, k + 1) - S(i + 1, j, k + 1) - S(i + 1, j + 1, k) +
                             S(i, j, k + 1) + S(i, j + 1, k) + S(i + 1, j, k) - S(i, j, k);
        if (occupied <= 0) continue;
        const Eigen::Vector3d cube_lo = t.resolution_m * (Eigen::Vector3d(i, j, k) + t.origin.cast<double>());
        double d = SegmentBoxDistance(p0, p1, cube_lo, cube_lo + Eigen::Vector3d::Constant(t.resolution_m)) - cap.r -
                   config_.clearance_margin_m;
        if (d < 0.5 * within_m && d < best) {
          // The capsule's end caps and corners overhang the shape: FCL's exact distance to this
          // voxel, where the capsule alone would certify (almost) nothing.
          Eigen::Isometry3d T = T_base_map;
          T.translation() = T_base_map * (cube_lo + Eigen::Vector3d::Constant(0.5 * t.resolution_m));
          voxel_object_->setTransform(fcl::Transform3d(T.matrix()));
          voxel_object_->computeAABB();
          d = std::max(d, FclDistance(slot.env_object.get(), voxel_object_.get()));
        }
        best = std::min(best, d);
        if (best <= 0.0) return 0.0;
      }
  return best;
}

bool CollisionChecker::ClearanceAt(const Vector6d& q, Clearance* out, CollisionReport* report) {
  if (report != nullptr) *report = CollisionReport();
  if (out == nullptr || !q.allFinite()) {
    collision_internal::ReportInvalidInput(report);
    return false;
  }
  try {
    UpdateShapePoses(q);
    if (CheckCurrent(report)) return false;
    const std::size_t n = shapes_.size();
    out->env_m.resize(n);
    out->table_m.resize(n);
    out->env_kind.resize(n);
    out->self_pair_m.resize(self_pairs_.size());
    const double table_z = config_.table_height_m + config_.table_margin_m;
    const double near = config_.clearance_exact_below_m;
    for (std::size_t i = 0; i < n; ++i) {
      const ShapeSlot& slot = shapes_[i];
      out->table_m[i] = slot.check_table
                            ? std::max(0.0, collision_internal::LowestZ(slot.shape, slot.T_base_shape) - table_z)
                            : kInf;
      double c = kInf;
      CollisionReport::Kind kind = CollisionReport::Kind::kNone;
      if (slot.check_environment) {
        for (const BoxSlot& box : boxes_) {
          const double gap = AabbGap(slot.env_object->getAABB(), box.object->getAABB());
          const double d = gap >= near ? gap : FclDistance(slot.env_object.get(), box.object.get());
          if (d < c) {
            c = d;
            kind = CollisionReport::Kind::kBox;
          }
        }
        if (octree_object_) {
          const double d = OctreeClearance(slot);
          if (d < c) {
            c = d;
            kind = CollisionReport::Kind::kOctree;
          }
        }
      }
      out->env_m[i] = c;
      out->env_kind[i] = kind;
    }
    for (std::size_t p = 0; p < self_pairs_.size(); ++p) {
      const ShapeSlot& a = shapes_[self_pairs_[p].first];
      const ShapeSlot& b = shapes_[self_pairs_[p].second];
      // The larger of two lower bounds: the AABB gap and the distance of enclosing capsules
      // (closed form); FCL's exact distance only when both are small.
      const double pad = config_.self_padding_m;
      const Capsule ca = Enclose(a.shape, a.T_base_shape, pad), cb = Enclose(b.shape, b.T_base_shape, pad);
      const double capsule_gap = SegmentDistance(ca.p0, ca.p1, cb.p0, cb.p1) - ca.r - cb.r - config_.clearance_margin_m;
      const double gap = std::max(AabbGap(a.self_object->getAABB(), b.self_object->getAABB()), capsule_gap);
      out->self_pair_m[p] = gap >= near ? gap : std::max(gap, FclDistance(a.self_object.get(), b.self_object.get()));
    }
    return true;
  } catch (const std::exception& e) {
    collision_internal::ReportInvalidInput(report, e.what());
    return false;
  }
}

}  // namespace pathformer
