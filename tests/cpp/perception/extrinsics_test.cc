#include "pathformer/perception/extrinsics.h"

#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

namespace pathformer {
namespace {

std::string TempPath(const std::string& name) {
  return "/tmp/pathformer_extrinsics_test_" + std::to_string(::getpid()) + "_" + name;
}

Eigen::Isometry3d SomePose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.712345678901234, -0.05, 0.6543210987654321);
  return T;
}

TEST(ExtrinsicsTest, SaveLoadRoundTripIsExact) {
  const std::string path = TempPath("roundtrip.yaml");
  const Eigen::Isometry3d T = SomePose();
  ASSERT_TRUE(SaveExtrinsics(path, T).ok());
  Eigen::Isometry3d back;
  const Status s = LoadExtrinsics(path, &back);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_LT((back.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  std::remove(path.c_str());
}

TEST(ExtrinsicsTest, RpyAndQuaternionAgree) {
  const std::string rpy =
      "T_base_camera:\n  translation_m: [0.1, 0.2, 0.3]\n  rotation_rpy_rad: [0.1, -0.4, 2.0]\n";
  Eigen::Isometry3d T;
  ASSERT_TRUE(ParseExtrinsicsYaml(rpy, &T).ok());
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(2.0, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  EXPECT_TRUE(T.linear().isApprox(R, 1e-12));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  // The writer's quaternion text parses to the same pose.
  Eigen::Isometry3d again;
  ASSERT_TRUE(ParseExtrinsicsYaml(ExtrinsicsToYaml(T), &again).ok());
  EXPECT_TRUE(again.isApprox(T, 1e-12));
  // Identity quaternion in xyzw order.
  ASSERT_TRUE(ParseExtrinsicsYaml(
      "T_base_camera: {translation_m: [0, 0, 0], rotation_xyzw: [0, 0, 0, 1]}", &T).ok());
  EXPECT_TRUE(T.linear().isIdentity(1e-15));
  // 90 deg about z: xyzw = (0, 0, s, s).
  ASSERT_TRUE(ParseExtrinsicsYaml("T_base_camera: {translation_m: [0, 0, 0], rotation_xyzw: "
                                  "[0, 0, 0.7071067811865476, 0.7071067811865476]}", &T).ok());
  EXPECT_TRUE((T.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
}

TEST(ExtrinsicsTest, MissingFileIsNotFound) {
  Eigen::Isometry3d T;
  const Status s = LoadExtrinsics("/nonexistent/dir/extrinsics.yaml", &T);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("/nonexistent/dir/extrinsics.yaml"), std::string::npos);
}

TEST(ExtrinsicsTest, BadDocumentsGiveReadableErrors) {
  struct Case {
    const char* yaml;
    const char* expect_in_message;
  };
  const Case cases[] = {
      {"", "T_base_camera"},
      {"something_else: 1\n", "T_base_camera"},
      {"T_base_camera: 3\n", "mapping"},
      {"T_base_camera: {rotation_xyzw: [0, 0, 0, 1]}", "translation_m"},
      {"T_base_camera: {translation_m: [0, 0, 0]}", "rotation_xyzw"},
      {"T_base_camera: {translation_m: [0, 0], rotation_xyzw: [0, 0, 0, 1]}", "3 numbers"},
      {"T_base_camera: {translation_m: [0, a, 0], rotation_xyzw: [0, 0, 0, 1]}", "not a number"},
      {"T_base_camera: {translation_m: [0, .nan, 0], rotation_xyzw: [0, 0, 0, 1]}", "not finite"},
      {"T_base_camera: {translation_m: [0, 0, .inf], rotation_xyzw: [0, 0, 0, 1]}", "not finite"},
      {"T_base_camera: {translation_m: [0, 0, 0], rotation_xyzw: [0, 0, 0, 2]}", "unit quaternion"},
      {"T_base_camera: {translation_m: [0, 0, 0], rotation_xyzw: [0, 0, 0, 0]}", "unit quaternion"},
      {"T_base_camera: {translation_m: [0, 0, 0], rotation_xyzw: [0, 0, 0, 1], "
       "rotation_rpy_rad: [0, 0, 0]}", "not both"},
      {"T_base_camera: {translation_m: [0, 0, 0], rotation_rpy_rad: [0, .nan, 0]}", "not finite"},
      {"T_base_camera: [unclosed", "YAML"},
  };
  for (const Case& c : cases) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    const Status s = ParseExtrinsicsYaml(c.yaml, &T);
    EXPECT_FALSE(s.ok()) << c.yaml;
    EXPECT_NE(s.message().find(c.expect_in_message), std::string::npos)
        << c.yaml << " -> " << s.ToString();
  }
}

TEST(ExtrinsicsTest, SaveRejectsNonRigidPose) {
  Eigen::Isometry3d T = SomePose();
  T.linear() *= 1.5;
  EXPECT_FALSE(SaveExtrinsics(TempPath("bad.yaml"), T).ok());
  EXPECT_FALSE(std::ifstream(TempPath("bad.yaml")).good());
  EXPECT_FALSE(SaveExtrinsics("/nonexistent/dir/x.yaml", SomePose()).ok());
}

ExtrinsicsRecord SomeRecord() {
  ExtrinsicsRecord r;
  r.pose = SomePose();
  r.camera_serial = "844212070123";
  r.has_calibration = true;
  r.setup = "eye_to_hand";
  r.method = "park+refine";
  r.date_utc = "2026-12-25T01:02:03Z";
  r.views = 2;
  r.reprojection_rms_px = 0.25;
  r.translation_rms_mm = 0.5;
  r.rotation_rms_deg = 0.01;
  r.per_view = {{0.2, 0.4, 0.01}, {0.3, 0.6, 0.02}};
  return r;
}

TEST(ExtrinsicsRecordTest, RoundTripKeepsEveryField) {
  const std::string path = TempPath("record.yaml");
  const ExtrinsicsRecord r = SomeRecord();
  ASSERT_TRUE(SaveExtrinsicsRecord(path, r).ok());
  Eigen::Isometry3d T;
  ExtrinsicsRecord back;
  const Status s = LoadExtrinsicsForCamera(path, "844212070123", &T, &back);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_LT((T.matrix() - r.pose.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(back.camera_serial, r.camera_serial);
  EXPECT_EQ(back.setup, "eye_to_hand");
  EXPECT_EQ(back.method, "park+refine");
  EXPECT_EQ(back.date_utc, r.date_utc);
  EXPECT_EQ(back.views, 2);
  EXPECT_DOUBLE_EQ(back.reprojection_rms_px, 0.25);
  ASSERT_EQ(back.per_view.size(), 2u);
  EXPECT_NEAR(back.per_view[1][1], 0.6, 1e-9);
  // The plain loader reads the same pose from the full file (other readers ignore the metadata).
  Eigen::Isometry3d plain;
  ASSERT_TRUE(LoadExtrinsics(path, &plain).ok());
  EXPECT_LT((plain.matrix() - r.pose.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  std::remove(path.c_str());
}

TEST(ExtrinsicsRecordTest, DaemonLoaderRefusesOtherCameras) {
  const std::string path = TempPath("serial.yaml");
  ASSERT_TRUE(SaveExtrinsicsRecord(path, SomeRecord()).ok());
  Eigen::Isometry3d T;
  Status s = LoadExtrinsicsForCamera(path, "000000000001", &T);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("is for camera '844212070123', not for the configured camera '000000000001'"),
            std::string::npos) << s.message();
  s = LoadExtrinsicsForCamera(path, "", &T);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("no camera_serial is configured"), std::string::npos) << s.message();
  EXPECT_EQ(LoadExtrinsicsForCamera(TempPath("missing.yaml"), "844212070123", &T).code(), StatusCode::kNotFound);
  // A file without a serial (hand-written, old format) cannot be checked: refused.
  ASSERT_TRUE(SaveExtrinsics(path, SomePose()).ok());
  s = LoadExtrinsicsForCamera(path, "844212070123", &T);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("has no camera_serial"), std::string::npos) << s.message();
  // An eye-in-hand file is not a fixed camera's pose.
  ExtrinsicsRecord hand = SomeRecord();
  hand.pose_key = "T_flange_camera";
  hand.setup = "eye_in_hand";
  ASSERT_TRUE(SaveExtrinsicsRecord(path, hand).ok());
  s = LoadExtrinsicsForCamera(path, "844212070123", &T);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("eye-in-hand"), std::string::npos) << s.message();
  // Malformed.
  std::ofstream(path) << "camera_serial: \"844212070123\"\nT_base_camera: {translation_m: [0, 0]}\n";
  s = LoadExtrinsicsForCamera(path, "844212070123", &T);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
  std::remove(path.c_str());
}

TEST(ExtrinsicsRecordTest, MetadataErrorsNameTheKey) {
  const std::string pose = "T_base_camera: {translation_m: [0, 0, 0], rotation_xyzw: [0, 0, 0, 1]}\n";
  struct Case {
    std::string yaml, expect;
  } cases[] = {
      {"camera_serial: [1]\n" + pose, "camera_serial must be a string"},
      {"calibration: 3\n" + pose, "calibration must be a mapping"},
      {"calibration: {setup: eye_on_hand}\n" + pose, "calibration.setup"},
      {"calibration: {setup: eye_in_hand}\n" + pose, "does not match the pose key"},
      {"calibration: {views: many}\n" + pose, "calibration.views"},
      {"calibration: {reprojection_rms_px: .nan}\n" + pose, "calibration.reprojection_rms_px"},
      {"calibration: {per_view: [[1, 2]]}\n" + pose, "calibration.per_view[0]"},
      {pose + "T_flange_camera: {translation_m: [0, 0, 0], rotation_xyzw: [0, 0, 0, 1]}\n", "not both"},
      {"camera_serial: x\n", "missing key 'T_base_camera'"},
  };
  for (const Case& c : cases) {
    ExtrinsicsRecord r;
    const Status s = ParseExtrinsicsRecord(c.yaml, &r);
    EXPECT_FALSE(s.ok()) << c.yaml;
    EXPECT_NE(s.message().find(c.expect), std::string::npos) << "want '" << c.expect << "' in: " << s.message();
  }
}

}  // namespace
}  // namespace pathformer
