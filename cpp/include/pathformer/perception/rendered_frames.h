// Reader of rendered RGB-D frames with ground truth, the format `python -m
// pathformer.sim.render_frames` writes (DIR/frames.json + DIR/frame_NNNN.npz): the perception
// tests' fixtures and the perception benchmark's workload.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/common/status.h"
#include "pathformer/perception/tabletop_perception.h"

namespace pathformer {

struct TruthObject {
  std::string label, shape, color;
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();  // the solid's centre, base frame
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();    // own axes; cylinder (2r, 2r, h)
  double yaw_rad = 0.0;
  int visible_px = 0;  // depth pixels that see the object
};

struct RenderedFrame {
  std::string file;   // the .npz, relative to the frames directory
  std::string level;  // the scene's clutter level
  int seed = 0;
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  std::vector<float> depth_m;       // row-major, 0 = no return
  std::vector<std::uint8_t> rgb;    // row-major RGB8, aligned
  std::vector<TruthObject> objects;
  // Optional (pathformer.trials.frames): frames of one non-empty sequence are consecutive and go
  // through one tracker in order; target / destination index objects (-1: none); the instruction
  // a trial sends about them.
  std::string sequence;
  int target = -1, destination = -1;
  std::string instruction;
  std::vector<double> q;  // the arm's joint positions (rad, joint1..6), empty when not recorded

  RgbdView View(std::int64_t utime = 0, bool with_color = true) const;
};

Status LoadRenderedFrames(const std::string& dir, std::vector<RenderedFrame>* out);

}  // namespace pathformer
