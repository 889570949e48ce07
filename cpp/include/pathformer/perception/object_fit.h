// The geometry of one segmented object: an oriented box or an upright cylinder standing on the
// table, from the cells of its height-grid segment.
//
// Footprint: the minimum-area rectangle around the convex hull of the cell centres (rotating
// calipers: the optimum has a side on a hull edge). Height: the height_quantile of the cells'
// highest points (robust to a stray noisy point). Shape: a box fills the corners of its rectangle,
// a disc leaves them empty; a near-square footprint with empty corners whose convex hull fills
// clearly less than the rectangle is a cylinder. A container
// is a box whose inside is much lower than its rim.
// Yaw convention: size_m.x() is the longer footprint side and lies along yaw in [-pi/2, pi/2);
// cylinders report yaw 0 and (diameter, diameter, height).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "pathformer/common/status.h"
#include "pathformer/perception/height_grid_segmenter.h"
#include "pathformer/perception/object_catalogue.h"
#include "pathformer/perception/table_plane.h"

namespace pathformer {

struct ObjectGeometry {
  ObjectShape shape = ObjectShape::kBox;
  Eigen::Vector3d centre_base_m = Eigen::Vector3d::Zero();  // the solid's centre (half height up)
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();         // (long side, short side, height)
  double yaw_rad = 0.0;
  // The minimum-area rectangle as seen ((long, short) along rect_yaw_rad, base x-y centre), kept
  // for a cylinder, whose yaw and size above are the disc's (a piece of a box can look round), and
  // when a part seen is completed (occluded_extent.h). rect_size_m zero: not from a fit.
  Eigen::Vector2d rect_centre_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d rect_size_m = Eigen::Vector2d::Zero();
  double rect_yaw_rad = 0.0;
  double fill_fraction = 0.0;     // occupied cell area / rectangle area
  double corner_fill = 0.0;       // fraction of the 4 rectangle corners occupied
  double hull_fill = -1.0;        // convex hull area / its minimum-area rectangle (square 1, disc pi/4); -1 unmeasured
  double low_inside_fraction = 0.0;  // cells below half height (a container's floor)
  float mean_rgb[3] = {0, 0, 0};  // mean colour of the upper cells' points; all 0 without colour
  bool has_color = false;
  // Footprint sides that something in front (or the image's edge) may have cut off
  // (occluded_extent.h): the extent across an open side is a lower bound. Sides: the long axis
  // (along yaw) at +x / -x of the object, the short axis at +y / -y.
  static constexpr std::uint8_t kOpenLongPlus = 1, kOpenLongMinus = 2, kOpenShortPlus = 4, kOpenShortMinus = 8;
  std::uint8_t open_sides = 0;
  bool long_open() const { return (open_sides & (kOpenLongPlus | kOpenLongMinus)) != 0; }
  bool short_open() const { return (open_sides & (kOpenShortPlus | kOpenShortMinus)) != 0; }
  // The base-frame axis-aligned box of the yawed footprint (x, y extents) and the height:
  // detection_t's convention.
  Eigen::Vector3d axis_aligned_size_m() const {
    const double c = std::abs(std::cos(yaw_rad)), s = std::abs(std::sin(yaw_rad));
    return {c * size_m.x() + s * size_m.y(), s * size_m.x() + c * size_m.y(), size_m.z()};
  }
};

class ObjectFitter {
 public:
  struct Config {
    double height_quantile = 0.9;
    double cylinder_max_aspect = 1.3;        // long / short side
    double cylinder_max_corner_fill = 0.5;   // corners occupied of 4, as a fraction
    // and its hull fills less of the rectangle than this (a disc pi/4; on rendered frames
    // cylinders 0.79-0.86, boxes 0.94-1.0 (p5-p95), so a small box with noisy corners stays a box)
    double cylinder_max_hull_fill = 0.9;
    double container_min_low_fraction = 0.3; // of the cells lower than half the height
    double container_min_side_m = 0.12;      // containers are large
    double color_min_height_fraction = 0.6;  // colour from cells at least this high (the top)
    // Footprint extents are the span of the cell centres plus this many cells. A cell is occupied
    // by any point, side faces and depth noise spread the points outward: on the twin's rendered
    // frames (both resolutions) the span alone is already within 1 mm of the truth at the median,
    // adding a cell overstated it by 5 mm (bench perception: size_error_mm).
    double extent_pad_cells = 0.0;
  };

  ObjectFitter() : ObjectFitter(Config{}) {}
  explicit ObjectFitter(const Config& config) : config_(config) {}

  // cells: the segment's cells (n >= 3). kInvalidArgument for fewer than 3 cells.
  Status Fit(const GridCell* cells, int n, double cell_m, const TablePlane& plane, ObjectGeometry* out);

 private:
  Config config_;
  std::vector<Eigen::Vector2d> pts_, hull_;
  std::vector<float> heights_;
};

}  // namespace pathformer
