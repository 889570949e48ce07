#include "pathformer/collision/swept_motion_bound.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

LinkKinematics Lite6() {
  LinkKinematics kin;
  EXPECT_TRUE(LinkKinematics::FromUrdfFile(PATHFORMER_DEFAULT_URDF, &kin).ok());
  return kin;
}

// Points on the surface and inside of a primitive (its frame): centre, face / rim points.
std::vector<Eigen::Vector3d> SamplePoints(const LinkShape& s, double pad) {
  std::vector<Eigen::Vector3d> pts{Eigen::Vector3d::Zero()};
  if (s.type == LinkShape::Type::kBox) {
    const Eigen::Vector3d h = 0.5 * s.size_m + Eigen::Vector3d::Constant(pad);
    for (int c = 0; c < 8; ++c) pts.emplace_back((c & 1) ? h.x() : -h.x(), (c & 2) ? h.y() : -h.y(), (c & 4) ? h.z() : -h.z());
  } else {
    const double r = s.radius_m + pad;
    const double h = s.type == LinkShape::Type::kCylinder ? 0.5 * s.length_m + pad : 0.0;
    for (int k = 0; k < 12; ++k) {
      const double a = 2.0 * M_PI * k / 12;
      pts.emplace_back(r * std::cos(a), r * std::sin(a), h);
      pts.emplace_back(r * std::cos(a), r * std::sin(a), -h);
    }
  }
  return pts;
}

// The space shape s occupies at q is the space it occupies at q with the joints it is invariant
// under held at qa's values: the points of that pose are the ones the bound speaks of.
Vector6d HoldInvariant(const SweptMotionBound& bound, int s, const Vector6d& qa, Vector6d q) {
  for (int j = 0; j < 6; ++j) {
    if (bound.InvariantUnder(s, j)) q[j] = qa[j];
  }
  return q;
}

// The bound holds for every point of every shape along random straight joint-space segments:
// the largest displacement from the start, sampled finely, never exceeds it.
TEST(SweptMotionBound, BoundsEveryPointAlongRandomSegments) {
  const LinkKinematics kin = Lite6();
  std::vector<int> links;
  std::vector<LinkShape> shapes;
  for (int i = 0; i < kin.num_links(); ++i) {
    for (const LinkShape& s : kin.links()[i].shapes) {
      links.push_back(i);
      shapes.push_back(s);
    }
  }
  constexpr double kPad = 0.01;
  const SweptMotionBound bound(kin, links, shapes, kPad);
  ASSERT_EQ(bound.num_shapes(), static_cast<int>(shapes.size()));
  std::mt19937 rng(20261225);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Isometry3d> T0, T;
  double tightest = 0.0;  // largest observed displacement / bound (how tight the bound is)
  for (int trial = 0; trial < 1500; ++trial) {
    Vector6d qa, qb;
    for (int j = 0; j < 6; ++j) {
      const double lo = kin.lower_rad()[j], hi = kin.upper_rad()[j];
      qa[j] = lo + (hi - lo) * u(rng);
      qb[j] = std::clamp(qa[j] + (u(rng) - 0.5) * (trial % 3 == 0 ? 2.0 : 0.4), lo, hi);
    }
    const Vector6d abs_dq = (qb - qa).cwiseAbs();
    kin.ComputeLinkPoses(qa, &T0);
    for (int s = 0; s < bound.num_shapes(); ++s) {
      const double b = bound.Displacement(s, abs_dq);
      const std::vector<Eigen::Vector3d> pts = SamplePoints(shapes[s], kPad);
      double worst = 0.0;
      for (int k = 1; k <= 20; ++k) {
        kin.ComputeLinkPoses(HoldInvariant(bound, s, qa, qa + (k / 20.0) * (qb - qa)), &T);
        for (const Eigen::Vector3d& p : pts) {
          const Eigen::Vector3d p0 = T0[links[s]] * shapes[s].T_link_shape * p;
          const Eigen::Vector3d p1 = T[links[s]] * shapes[s].T_link_shape * p;
          worst = std::max(worst, (p1 - p0).norm());
        }
      }
      ASSERT_LE(worst, b + 1e-12) << "shape " << s << " of link " << kin.links()[links[s]].name;
      if (b > 0.0) tightest = std::max(tightest, worst / b);
    }
  }
  // Not vacuous: on some segment the bound is within a factor 2 of what happens.
  EXPECT_GT(tightest, 0.5);
}

// The anchored bound (lever arms measured at the segment's start) holds too, for all motion and
// for vertical motion, and is tighter than the configuration-free one.
TEST(SweptMotionBound, AnchoredBoundHoldsAndIsTighter) {
  const LinkKinematics kin = Lite6();
  std::vector<int> links;
  std::vector<LinkShape> shapes;
  for (int i = 0; i < kin.num_links(); ++i) {
    for (const LinkShape& s : kin.links()[i].shapes) {
      links.push_back(i);
      shapes.push_back(s);
    }
  }
  constexpr double kPad = 0.01;
  const SweptMotionBound bound(kin, links, shapes, kPad);
  std::mt19937 rng(1225);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Isometry3d> T0, T;
  SweptMotionBound::AnchorMatrix D;
  double anchored_sum = 0.0, free_sum = 0.0;
  for (int trial = 0; trial < 1500; ++trial) {
    Vector6d qa, qb;
    for (int j = 0; j < 6; ++j) {
      const double lo = kin.lower_rad()[j], hi = kin.upper_rad()[j];
      qa[j] = lo + (hi - lo) * u(rng);
      qb[j] = std::clamp(qa[j] + (u(rng) - 0.5) * (trial % 3 == 0 ? 2.0 : 0.4), lo, hi);
    }
    const Vector6d e = (qb - qa).cwiseAbs();
    kin.ComputeLinkPoses(qa, &T0);
    bound.AnchorLevers(T0, &D);
    for (int s = 0; s < bound.num_shapes(); ++s) {
      double all = 0.0, vertical = 0.0;
      bound.Displacements(s, D, e, &all, &vertical);
      ASSERT_LE(vertical, all + 1e-12);
      double worst = 0.0, worst_z = 0.0;
      for (int k = 1; k <= 20; ++k) {
        kin.ComputeLinkPoses(HoldInvariant(bound, s, qa, qa + (k / 20.0) * (qb - qa)), &T);
        for (const Eigen::Vector3d& p : SamplePoints(shapes[s], kPad)) {
          const Eigen::Vector3d d = T[links[s]] * shapes[s].T_link_shape * p - T0[links[s]] * shapes[s].T_link_shape * p;
          worst = std::max(worst, d.norm());
          worst_z = std::max(worst_z, std::abs(d.z()));
        }
      }
      ASSERT_LE(worst, all + 1e-12) << "shape " << s << " trial " << trial;
      ASSERT_LE(worst_z, vertical + 1e-12) << "shape " << s << " trial " << trial;
      anchored_sum += all;
      free_sum += bound.Displacement(s, e);
    }
  }
  EXPECT_LT(anchored_sum, 0.95 * free_sum);
}

TEST(SweptMotionBound, LeverArmsComeFromTheUrdf) {
  const LinkKinematics kin = Lite6();
  const int base = kin.FindLink("link_base"), gripper = kin.FindLink("gripper"), link1 = kin.FindLink("link1");
  ASSERT_GE(gripper, 0);
  const SweptMotionBound bound(kin, {base, link1, gripper},
                               {kin.links()[base].shapes[0], kin.links()[link1].shapes[0], kin.links()[gripper].shapes[0]}, 0.0);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(bound.lever(0, j), 0.0);  // static: nothing moves it
  // link1's cylinder sits on and along joint1's axis: turning joint1 leaves the space it occupies
  // unchanged, and no later joint moves it.
  EXPECT_TRUE(bound.InvariantUnder(1, 0));
  for (int j = 0; j < 6; ++j) EXPECT_EQ(bound.lever(1, j), 0.0);
  EXPECT_FALSE(bound.InvariantUnder(2, 5));  // the gripper box is not symmetric about joint6
  // The gripper moves with every joint; joint2's lever is at least the upper arm + forearm.
  for (int j = 0; j < 6; ++j) EXPECT_GT(bound.lever(2, j), 0.0);
  EXPECT_GT(bound.lever(2, 1), 0.4);
  EXPECT_LT(bound.lever(2, 5), 0.1);  // joint6 turns the gripper about its own axis
}

}  // namespace
}  // namespace pathformer
