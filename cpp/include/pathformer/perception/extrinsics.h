// The camera extrinsics file: written by calibration (pathformer_calibrate solve), read at start.
//
//   camera_serial: "123456789012"          # the camera this calibration belongs to
//   calibration:                           # how it was made (written by the calibration tool)
//     setup: eye_to_hand                   # eye_to_hand | eye_in_hand
//     method: park+refine                  # closed-form solver (+ reprojection refinement)
//     date_utc: "2026-12-25T01:02:03Z"
//     views: 16
//     reprojection_rms_px: 0.12            # RMS over the views
//     translation_rms_mm: 0.3
//     rotation_rms_deg: 0.02
//     per_view:                            # [reprojection_px, translation_mm, rotation_deg] per view
//       - [0.11, 0.2, 0.01]
//   T_base_camera:                         # fixed camera (eye-to-hand); or T_flange_camera (eye-in-hand)
//     translation_m: [x, y, z]
//     rotation_xyzw: [qx, qy, qz, qw]      # unit quaternion (|q| within 1e-3 of 1), or
//     rotation_rpy_rad: [roll, pitch, yaw] # R = Rz(yaw) * Ry(pitch) * Rx(roll) (URDF convention)
//
// The pose: camera optical frame (x right, y down, z forward) in the robot base frame (or in the
// flange frame, link6 of the URDF). Exactly one pose key, exactly one rotation key. Save writes the
// quaternion with 17 significant digits (a round trip is exact) and RPY angles as a comment.
//
// Depth frames carry no camera serial, so the daemon declares which camera it expects (its config
// key camera_serial, the serial the camera process is started with) and LoadExtrinsicsForCamera
// refuses a file for another camera, one without a serial, or an eye-in-hand file.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/common/status.h"

namespace pathformer {

struct ExtrinsicsRecord {
  std::string pose_key = "T_base_camera";  // "T_base_camera" or "T_flange_camera"
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  std::string camera_serial;               // "" when the file has none (hand-written)
  bool has_calibration = false;            // the `calibration` block is present
  std::string setup, method, date_utc;
  int views = 0;
  double reprojection_rms_px = 0.0, translation_rms_mm = 0.0, rotation_rms_deg = 0.0;
  std::vector<std::array<double, 3>> per_view;
};

// Parses a whole file's text; errors name the missing / invalid key.
Status ParseExtrinsicsRecord(const std::string& yaml_text, ExtrinsicsRecord* out);
std::string ExtrinsicsRecordToYaml(const ExtrinsicsRecord& r);
// Validates the pose, then writes atomically (temporary file + rename).
Status SaveExtrinsicsRecord(const std::string& path, const ExtrinsicsRecord& r);

// What the daemon calls: the file must exist (kNotFound), parse (kInvalidArgument), hold
// T_base_camera and name camera expected_serial (kFailedPrecondition otherwise, also when
// expected_serial is empty). record (optional) receives the whole file.
Status LoadExtrinsicsForCamera(const std::string& path, const std::string& expected_serial,
                               Eigen::Isometry3d* T_base_camera, ExtrinsicsRecord* record = nullptr);

// T_base_camera alone, with no serial check (tools and tests). Other keys are ignored.
Status ParseExtrinsicsYaml(const std::string& yaml_text, Eigen::Isometry3d* T_base_camera);
// Reads `path`; kNotFound when the file does not exist.
Status LoadExtrinsics(const std::string& path, Eigen::Isometry3d* T_base_camera);
std::string ExtrinsicsToYaml(const Eigen::Isometry3d& T_base_camera);
Status SaveExtrinsics(const std::string& path, const Eigen::Isometry3d& T_base_camera);

}  // namespace pathformer
