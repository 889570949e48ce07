// `pathformer_calibrate collect`: drives the arm through a pose set through the daemon (reach
// requests on the task channel, the same bytes pathformer_cmd sends), waits until the arm is still,
// captures a frame and the joint state, checks that the board is visible, and writes the views file
// that `solve` reads. --manual instead lets a person move the arm (freedrive or the pendant) and
// captures on Enter.
//
// Frame sources (FrameSource): --capture-cmd "CMD" runs CMD with the output image path appended
// (any tool that writes an 8-bit PNG / JPEG of the calibration camera: a RealSense snapshot, a
// vendor viewer, a test fixture). The source is an interface so that a bus source (the colour
// image of depth_frame_t) plugs in without touching the collect loop.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "pathformer/common/status.h"

namespace pathformer::calibrate {

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Captures one frame into `path` and returns it decoded (8-bit grey or BGR).
  virtual Status Capture(const std::string& path, cv::Mat* image) = 0;
};

// Runs `command` + " " + path through the shell; the command must exit 0 and write the image.
class CommandFrameSource : public FrameSource {
 public:
  explicit CommandFrameSource(std::string command) : command_(std::move(command)) {}
  Status Capture(const std::string& path, cv::Mat* image) override;

 private:
  std::string command_;
};

// Reach targets from a YAML file `targets_mm: [[x, y, z], [x, y, z, tilt_x_deg, tilt_y_deg], ...]`:
// the TCP (base frame, millimetres) and, optionally, the tool's tilt from pointing down (degrees
// about the base x, then y axis; at most 45), which the daemon's tilted reach executes
// ("reach X Y Z tilt A B"). Tool-down poses turn the flange about the vertical only; hand-eye
// needs the tilted ones. Each entry: {x, y, z, tilt_x_deg, tilt_y_deg} (tilt 0 when not given).
Status LoadReachTargets(const std::string& path, std::vector<std::array<double, 5>>* targets);

// The mode's main: arguments after "collect". Exit status 0 / 1 / 2 as the tool's.
int Collect(const std::vector<std::string>& args);

}  // namespace pathformer::calibrate
