// The camera extrinsics T_base_camera (camera optical frame in the robot base frame) as a YAML
// file: written by calibration, read at start.
//
//   T_base_camera:
//     translation_m: [x, y, z]
//     rotation_xyzw: [qx, qy, qz, qw]      # unit quaternion (|q| within 1e-3 of 1), or
//     rotation_rpy_rad: [roll, pitch, yaw] # R = Rz(yaw) * Ry(pitch) * Rx(roll) (URDF convention)
//
// Exactly one rotation key. Save writes the quaternion (17 significant digits, so a round trip is
// exact) and the RPY angles as a comment for people.
#pragma once

#include <string>

#include <Eigen/Geometry>

#include "pathformer/common/status.h"

namespace pathformer {

// Parses YAML text. Errors name the missing/invalid key.
Status ParseExtrinsicsYaml(const std::string& yaml_text, Eigen::Isometry3d* T_base_camera);
// Reads `path`; kNotFound when the file does not exist.
Status LoadExtrinsics(const std::string& path, Eigen::Isometry3d* T_base_camera);

std::string ExtrinsicsToYaml(const Eigen::Isometry3d& T_base_camera);
// Validates T_base_camera, then writes it atomically (temporary file + rename).
Status SaveExtrinsics(const std::string& path, const Eigen::Isometry3d& T_base_camera);

}  // namespace pathformer
