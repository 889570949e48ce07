// What is on the table, from one RGB-D frame at a time: the pipeline
//   depth (+ aligned colour) -> base-frame points -> table plane (RANSAC) -> height grid ->
//   connected components -> box / cylinder fit -> label + colour name -> tracker.
// Pure computation: no I/O, no threads; every buffer is kept across frames.
//
// Bad input is an error value and leaves the tracker as it was: a null or empty depth buffer, a
// frame without enough valid depth (all zero / NaN), a colour image whose size is not
// width * height * 3, intrinsics or a pose that are not finite, a frame with no table in view.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/common/status.h"
#include "pathformer/perception/height_grid_segmenter.h"
#include "pathformer/perception/object_catalogue.h"
#include "pathformer/perception/object_classifier.h"
#include "pathformer/perception/object_fit.h"
#include "pathformer/perception/object_tracker.h"
#include "pathformer/perception/occluded_extent.h"
#include "pathformer/perception/robot_self_filter.h"
#include "pathformer/perception/table_plane.h"

namespace pathformer {

// A non-owning RGB-D frame: depth in metres along the optical axis (0 / NaN = no return), colour
// (optional) aligned pixel for pixel, both row-major width x height.
struct RgbdView {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  const float* depth_m = nullptr;
  std::size_t depth_size = 0;             // values in depth_m
  const std::uint8_t* rgb = nullptr;      // nullptr = no colour
  std::size_t rgb_size = 0;               // bytes in rgb
  std::int64_t utime = 0;
  // The arm at the frame's joint state (nullptr or unposed = none): its points are dropped
  // before the table fit, so the arm never becomes an object.
  const RobotSelfFilter* self_filter = nullptr;
};

struct PerceptionTimings {
  double points_ms = 0, plane_ms = 0, segment_ms = 0, fit_ms = 0, track_ms = 0, total_ms = 0;
};

struct PerceptionFrame {
  TablePlane plane;
  std::vector<FrameObject> objects;  // this frame's detections
  int num_valid_points = 0;
  int num_robot_points = 0;  // dropped by the self-filter
  PerceptionTimings timings;
};

class TabletopPerception {
 public:
  struct Config {
    int stride = 1;                  // pixel subsampling in u and v
    double min_range_m = 0.1, max_range_m = 3.0;
    double min_valid_fraction = 0.05;  // of the sampled pixels, else "empty frame"
    TablePlaneFitter::Config plane;
    HeightGridSegmenter::Config grid;
    ObjectFitter::Config fit;
    ObjectClassifier::Config classifier;
    ObjectTracker::Config tracker;
    double occlusion_margin_m = 0.03;  // a surface this much in front of a track hides it
    // Link grid cells across the empty cells that sparse sampling leaves (far surfaces, a 320x240
    // camera), from the camera's pose and focal length (HeightGridSegmenter::SetSampling).
    bool sparse_linking = true;
    // Objects seen in part: the footprint sides that something in front may have cut
    // (occluded_extent.h) make those extents lower bounds for the label, and a labelled object
    // is grown to its class's least size under the hidden part.
    bool partial_views = true;
    OccludedExtent::Config occlusion;
  };

  explicit TabletopPerception(const ObjectCatalogue& catalogue = ObjectCatalogue::Default())
      : TabletopPerception(Config{}, catalogue) {}
  TabletopPerception(const Config& config, const ObjectCatalogue& catalogue = ObjectCatalogue::Default());

  static Status ValidateConfig(const Config& config);

  // One frame: detections into *out and the tracker updated. On error the tracker is unchanged.
  Status Process(const RgbdView& frame, PerceptionFrame* out);

  const std::vector<Track>& tracks() const { return tracker_.tracks(); }
  const ObjectCatalogue& catalogue() const { return catalogue_; }
  ObjectTracker& tracker() { return tracker_; }

 private:
  Status Check(const RgbdView& f) const;
  Visibility VisibleFrom(const RgbdView& f, const Eigen::Vector3d& p_base) const;

  Config config_;
  const ObjectCatalogue& catalogue_;
  TablePlaneFitter plane_;
  HeightGridSegmenter grid_;
  ObjectFitter fitter_;
  ObjectClassifier classifier_;
  OccludedExtent occluded_;
  ObjectTracker tracker_;
  std::vector<Eigen::Vector3f> points_;
  std::vector<std::int32_t> pixel_;   // pixel index of each point
  std::vector<GridSegment> segments_;
  struct Piece {  // a fitted segment; root: the piece it was merged into (itself if none)
    ObjectGeometry geometry;
    int segment = 0, root = 0;
  };
  std::vector<Piece> pieces_;
  std::vector<GridCell> merged_cells_;
  double max_footprint_m_ = 0.0;  // the catalogue's largest footprint side, plus error
};

}  // namespace pathformer
