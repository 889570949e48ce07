// Objects on the table as connected components of a height grid.
// Touching objects of different heights are told apart by the height jump between neighbouring
// cells; a low component inside a much taller one's bounding box (a container's floor inside its
// walls) joins it.
//
// Every point above the table plane falls into a square cell of a fixed grid over the base x-y
// plane (the plane is near horizontal, so base x-y is its parametrisation); a cell keeps its
// highest point, its point count and the summed colour of its points. Cells with at least
// min_points_per_cell points higher than min_height_m are "occupied"; 8-connected occupied cells
// form a segment. The grid, labels and the flood-fill stack are allocated once (Reset() clears
// what the last frame touched), so a frame costs no allocation after the first.
// Invariant: a segment's cells are contiguous in cells(), [first_cell, first_cell + num_cells).
#pragma once

#include <cstdint>
#include <vector>

#include "pathformer/common/status.h"

namespace pathformer {

struct GridCell {
  float x_m = 0.0f, y_m = 0.0f;   // cell centre, base frame
  float max_height_m = 0.0f;      // highest point above the table plane
  float rgb_sum[3] = {0, 0, 0};   // summed colour of the cell's coloured points, [0, 255] each
  int num_points = 0;
  int num_colored = 0;
};

struct GridSegment {
  int first_cell = 0;   // into HeightGridSegmenter::cells()
  int num_cells = 0;
  int num_points = 0;
  float max_height_m = 0.0f;
  bool touches_border = false;  // reaches the grid's edge: may extend beyond it
};

class HeightGridSegmenter {
 public:
  struct Config {
    double cell_m = 0.005;
    double x_min_m = -0.6, x_max_m = 0.6;   // grid extent, base frame
    double y_min_m = -0.6, y_max_m = 0.6;
    double min_height_m = 0.005;  // above the plane: below is table (plus noise)
    double max_height_m = 0.6;    // above: not a tabletop object (an arm, a person)
    int min_points_per_cell = 1;
    int min_cells = 8;            // smaller components are noise
    // Neighbours whose heights differ by more than max(split_height_m, split_height_fraction x
    // the higher) belong to different objects (touching objects of different heights).
    double split_height_m = 0.03;
    double split_height_fraction = 0.35;
    // Sparse sampling (a far surface, a coarse camera) leaves empty cells inside an object: a cell
    // then also links to occupied cells up to ceil(spacing / cell_m) cells away, spacing being the
    // camera's sample spacing on a level surface there (SetSampling), capped at max_link_cells.
    int max_link_cells = 3;
  };

  HeightGridSegmenter() : HeightGridSegmenter(Config{}) {}
  explicit HeightGridSegmenter(const Config& config);

  static Status ValidateConfig(const Config& config);
  const Config& config() const { return config_; }

  // Starts a frame.
  void Reset();
  // The camera's centre (base frame) and the angle between neighbouring samples (radians: pixel
  // stride / focal length), for the sample spacing of each cell; angle 0 (the default) links
  // the 8 neighbours only.
  void SetSampling(float camera_x_m, float camera_y_m, float camera_z_m, float sample_angle_rad) {
    cam_[0] = camera_x_m;
    cam_[1] = camera_y_m;
    cam_[2] = camera_z_m;
    sample_angle_ = sample_angle_rad;
  }
  // One point: base x, y (metres), height above the plane, colour (nullptr = none). Points outside
  // the grid or the height band are ignored.
  void Add(float x_m, float y_m, float height_m, const std::uint8_t* rgb) {
    if (!(height_m >= min_h_ && height_m <= max_h_)) return;
    const float fx = (x_m - x0_) * inv_cell_, fy = (y_m - y0_) * inv_cell_;
    if (!(fx >= 0.0f && fy >= 0.0f && fx < nx_ && fy < ny_)) return;
    const int i = static_cast<int>(fy) * nx_ + static_cast<int>(fx);
    Acc& a = acc_[i];
    if (a.n == 0) touched_.push_back(i);
    ++a.n;
    if (height_m > a.h) a.h = height_m;
    if (rgb != nullptr) {
      a.rgb[0] += rgb[0];
      a.rgb[1] += rgb[1];
      a.rgb[2] += rgb[2];
      ++a.nc;
    }
  }
  // Connected components of the occupied cells, largest first.
  void Segment(std::vector<GridSegment>* out);

  const std::vector<GridCell>& cells() const { return cells_; }
  double cell_m() const { return config_.cell_m; }

 private:
  struct Acc {
    float h = 0.0f;
    float rgb[3] = {0, 0, 0};
    int n = 0, nc = 0;
  };
  Config config_;
  int nx_ = 0, ny_ = 0;
  float x0_ = 0, y0_ = 0, inv_cell_ = 1, min_h_ = 0, max_h_ = 0;
  float cam_[3] = {0, 0, 0}, sample_angle_ = 0.0f;
  int LinkRadius(int cx, int cy, float h) const;
  std::vector<Acc> acc_;
  std::vector<int> touched_;   // cells with points this frame
  std::vector<int> label_;     // -1 unvisited / not occupied, else segment index
  std::vector<int> stack_;
  std::vector<GridCell> cells_;
  struct Comp {
    int n = 0, root = 0, count = 0, first = 0, fill = 0, points = 0;
    float max_h = 0, x0 = 0, x1 = 0, y0 = 0, y1 = 0;  // bounding box in cell indices
    double sx = 0, sy = 0;
    bool border = false;
  };
  std::vector<Comp> comps_;
};

}  // namespace pathformer
