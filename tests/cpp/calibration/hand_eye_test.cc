#include "pathformer/calibration/hand_eye.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace pathformer {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Isometry3d Pose(const Eigen::Vector3d& t, const Eigen::Vector3d& axis, double angle_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

double AngleDeg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() / kDeg; }

PinholeCamera Intrinsics() {
  PinholeCamera k;
  k.width = 1280;
  k.height = 720;
  k.fx = k.fy = 834.0;
  k.cx = 639.5;
  k.cy = 359.5;
  return k;
}

struct Scenario {
  HandEyeSetup setup;
  Eigen::Isometry3d X, Y;
  std::vector<HandEyeView> views;
};

// Views whose board corners are projected through the truth (with pixel noise): what the detector
// would return. Flange poses: random tilts about two axes when `two_axes`, else yaw only (the
// tool-down poses of a reach set). Views with corners outside the image or behind the camera are
// dropped.
Scenario Make(HandEyeSetup setup, int n, bool two_axes, double pixel_sigma, unsigned seed,
              const CharucoTarget& target) {
  Scenario s;
  s.setup = setup;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, pixel_sigma);
  const PinholeCamera k = Intrinsics();
  // Board centre at the origin of a frame G; camera looks at it from ~0.7 m.
  const Eigen::Vector3d centre(target.width_m() / 2, target.height_m() / 2, 0.0);
  if (setup == HandEyeSetup::kEyeToHand) {
    s.X = Pose({0.62, 0.0, 0.95}, {0.9, 0.3, 0.1}, 2.6);            // T_base_camera
    s.Y = Pose({0.01, -0.02, 0.075}, {0.2, 0.1, 1.0}, 0.4);         // T_flange_board
  } else {
    s.X = Pose({0.0, -0.055, 0.03}, {1.0, 0.1, 0.0}, 0.17);         // T_flange_camera
    s.Y = Pose({0.15, -0.1, 0.0005}, {0.0, 0.0, 1.0}, 0.3);         // T_base_board
  }
  int attempts = 0;
  while (static_cast<int>(s.views.size()) < n && attempts++ < 100000) {
    // The camera-board pose: looking at the board centre from 0.5-0.9 m, tilted.
    const double tilt_x = two_axes ? 35.0 * kDeg * u(rng) : 0.0;
    const double tilt_y = two_axes ? 35.0 * kDeg * u(rng) : 0.0;
    const double roll = 60.0 * kDeg * u(rng);
    Eigen::Isometry3d C = Eigen::Isometry3d::Identity();  // T_camera_board
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY()))
                                  .toRotationMatrix();
    C.linear() = R;
    C.translation() = Eigen::Vector3d(0.1 * u(rng), 0.05 * u(rng), 0.7 + 0.2 * u(rng)) - R * centre;
    // C = X^-1 B Y  =>  B = X C Y^-1
    const Eigen::Isometry3d B = s.X * C * s.Y.inverse();
    HandEyeView v;
    v.T_base_flange = setup == HandEyeSetup::kEyeToHand ? B : B.inverse();
    v.board.T_camera_board = C;
    bool inside = true;
    for (int id = 0; id < target.num_corners(); ++id) {
      const Eigen::Vector3d p = C * target.Corner(id);
      const double px = k.fx * p.x() / p.z() + k.cx + noise(rng), py = k.fy * p.y() / p.z() + k.cy + noise(rng);
      inside &= p.z() > 0.1 && px > 0 && py > 0 && px < k.width - 1 && py < k.height - 1;
      v.board.corner_ids.push_back(id);
      v.board.pixels.emplace_back(px, py);
    }
    if (!inside) continue;
    // The per-view pose the detector would estimate from the noisy corners.
    std::vector<cv::Point3d> obj;
    for (int id : v.board.corner_ids) {
      const Eigen::Vector3d p = target.Corner(id);
      obj.emplace_back(p.x(), p.y(), p.z());
    }
    cv::Mat rvec, tvec, Rm;
    cv::solvePnP(obj, v.board.pixels, k.CameraMatrix(), k.DistortionCoeffs(), rvec, tvec, false, cv::SOLVEPNP_IPPE);
    cv::Rodrigues(rvec, Rm);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) v.board.T_camera_board.linear()(r, c) = Rm.at<double>(r, c);
      v.board.T_camera_board.translation()(r) = tvec.at<double>(r);
    }
    s.views.push_back(v);
  }
  return s;
}

class HandEyeTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(CharucoTarget::Create(BoardConfig(), &target_).ok()); }
  CharucoTarget target_;
};

TEST_F(HandEyeTest, RecoversBothSetupsWithEveryMethod) {
  for (HandEyeSetup setup : {HandEyeSetup::kEyeToHand, HandEyeSetup::kEyeInHand}) {
    const Scenario s = Make(setup, 15, true, 0.3, 7, target_);
    ASSERT_EQ(s.views.size(), 15u);
    for (const char* method : {"tsai", "park", "horaud", "andreff", "daniilidis", "shah", "li"}) {
      HandEyeConfig cfg;
      cfg.setup = setup;
      cfg.method = method;
      HandEyeResult r;
      const Status st = SolveHandEye(s.views, target_, Intrinsics(), cfg, &r);
      ASSERT_TRUE(st.ok()) << HandEyeSetupName(setup) << " " << method << ": " << st.ToString();
      EXPECT_EQ(r.method, std::string(method) + "+refine");
      EXPECT_LT((r.X.translation() - s.X.translation()).norm() * 1000.0, 1.0) << method;
      EXPECT_LT(AngleDeg(r.X.linear().transpose() * s.X.linear()), 0.05) << method;
      EXPECT_LT(r.rms_reprojection_px, 0.6) << method;
      EXPECT_EQ(r.per_view.size(), s.views.size());
    }
  }
}

TEST_F(HandEyeTest, RefinementBeatsTheClosedFormUnderNoise) {
  const Scenario s = Make(HandEyeSetup::kEyeToHand, 15, true, 1.0, 11, target_);
  HandEyeConfig cfg;
  cfg.method = "park";
  cfg.refine = false;
  cfg.max_view_reprojection_px = cfg.max_rms_reprojection_px = 100.0;  // compare, do not refuse
  cfg.max_view_translation_mm = cfg.max_view_rotation_deg = 100.0;
  HandEyeResult closed, refined;
  const Status sc = SolveHandEye(s.views, target_, Intrinsics(), cfg, &closed);
  ASSERT_TRUE(sc.ok()) << sc.ToString();
  cfg.refine = true;
  ASSERT_TRUE(SolveHandEye(s.views, target_, Intrinsics(), cfg, &refined).ok());
  EXPECT_LT(refined.rms_reprojection_px, closed.rms_reprojection_px);
  EXPECT_LE((refined.X.translation() - s.X.translation()).norm(), (closed.X.translation() - s.X.translation()).norm());
}

TEST_F(HandEyeTest, RefusesTooFewViews) {
  const Scenario s = Make(HandEyeSetup::kEyeToHand, 9, true, 0.3, 3, target_);
  HandEyeResult r;
  const Status st = SolveHandEye(s.views, target_, Intrinsics(), HandEyeConfig(), &r);
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("too few views: 9"), std::string::npos) << st.message();
}

TEST_F(HandEyeTest, RefusesRotationsAboutOneAxis) {
  // Eye-in-hand, camera rolled about its own axis only: the flange turns about one axis.
  Scenario s = Make(HandEyeSetup::kEyeInHand, 15, false, 0.3, 5, target_);
  ASSERT_EQ(s.views.size(), 15u);
  HandEyeConfig cfg;
  cfg.setup = HandEyeSetup::kEyeInHand;
  HandEyeResult r;
  const Status st = SolveHandEye(s.views, target_, Intrinsics(), cfg, &r);
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition) << st.ToString();
  EXPECT_NE(st.message().find("too similar"), std::string::npos) << st.message();
  EXPECT_GT(r.rotation_spread_deg[0], 10.0);
  EXPECT_LT(r.rotation_spread_deg[1], 1.0);
}

TEST_F(HandEyeTest, RefusesLargeResidualsAndNamesTheView) {
  Scenario s = Make(HandEyeSetup::kEyeToHand, 15, true, 0.3, 9, target_);
  s.views[4].T_base_flange.translation() += Eigen::Vector3d(0.02, 0.0, 0.0);  // a 20 mm robot error
  HandEyeResult r;
  const Status st = SolveHandEye(s.views, target_, Intrinsics(), HandEyeConfig(), &r);
  EXPECT_EQ(st.code(), StatusCode::kNoSolution) << st.ToString();
  EXPECT_NE(st.message().find("view 4"), std::string::npos) << st.message();
  EXPECT_EQ(r.refusal, st.message());
  ASSERT_EQ(r.per_view.size(), 15u);
}

TEST_F(HandEyeTest, RefusesNonFinitePosesAndUnknownMethods) {
  Scenario s = Make(HandEyeSetup::kEyeToHand, 12, true, 0.3, 13, target_);
  HandEyeConfig cfg;
  cfg.method = "magic";
  HandEyeResult r;
  EXPECT_EQ(SolveHandEye(s.views, target_, Intrinsics(), cfg, &r).code(), StatusCode::kInvalidArgument);
  s.views[2].T_base_flange.translation().x() = std::nan("");
  const Status st = SolveHandEye(s.views, target_, Intrinsics(), HandEyeConfig(), &r);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("view 2"), std::string::npos) << st.message();
}

TEST(RotationSpread, SeparatesOneAxisFromTwo) {
  std::vector<Eigen::Isometry3d> yaw, tilt;
  for (int i = 0; i < 12; ++i) {
    yaw.push_back(Pose({0, 0, 0}, {0, 0, 1}, (i - 6) * 8.0 * kDeg));
    tilt.push_back(Pose({0, 0, 0}, {std::cos(i), std::sin(i), 0.3}, 20.0 * kDeg));
  }
  double a = 0, b = 0;
  RotationSpreadDeg(yaw, &a, &b);
  EXPECT_GT(a, 20.0);
  EXPECT_LT(b, 1e-6);
  RotationSpreadDeg(tilt, &a, &b);
  EXPECT_GT(b, 10.0);
}

}  // namespace
}  // namespace pathformer
