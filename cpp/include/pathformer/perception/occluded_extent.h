// An object seen only in part: which sides of its fitted footprint something in front of it (or
// the image's edge) may have cut off, and its completion to the least size of its class.
//
// A footprint side is *open* when the camera cannot see just beyond it at the object's top
// height: probes a little outside the side, at the top's height above the plane, are projected
// into the depth image, and a return well in front of a probe (or a probe outside the image)
// means the top may go on there unseen. A true edge passes: beyond the near side the camera
// looks down at the table, beyond the far side its rays pass over the top (they descend), so
// neither return is in front of the probe. Only the top is probed, because the footprint comes
// from the highest points: a lower occluder hides a side face, not the footprint.
//
// The classifier then reads an open extent as a lower bound on the class's extent, and
// Complete() grows a cut extent to the class's least one, towards the open side, so that the
// centre a grasp aims at moves under the hidden part rather than staying on the seen sliver.
// A segment split by a thin occluder in front (a bottle before a carton) comes in pieces with
// facing open sides; SameObjectBehind() tells when they are one object, to be fitted as one.
#pragma once

#include <cstdint>

#include <Eigen/Geometry>

#include "pathformer/perception/object_catalogue.h"
#include "pathformer/perception/object_fit.h"
#include "pathformer/perception/table_plane.h"

namespace pathformer {

// A depth image and its camera, non-owning: depth along the optical axis, metres, 0 / NaN = none.
struct DepthImageView {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Isometry3d T_camera_base = Eigen::Isometry3d::Identity();
  const float* depth_m = nullptr;  // width x height, row-major
};

class OccludedExtent {
 public:
  struct Config {
    double probe_out_m = 0.008;      // how far beyond a side the probes sit (about 1.5 grid cells)
    int probes_per_side = 5;         // spread over the middle 80 % of the side
    // A return this much in front of a probe hides it (the twin's depth noise at 1.4 m is about
    // 3.4 mm; a top seen past the far edge is closer by less than this only within a few mm).
    double hidden_margin_m = 0.02;
    double min_hidden_fraction = 0.34;  // of a side's probes with a return (or out of view)
    // Two pieces of one object on either side of an occluder (SameObjectBehind): centres at
    // most this far apart (the largest footprint side in the catalogue is 0.30 m), tops within
    // max(merge_height_m, merge_height_fraction x the higher), mean colours alike (chromaticity
    // r, g, b / (r + g + b) within merge_chroma_distance, brightness within a ratio: one piece
    // may take in a shaded side face), the gap probed every merge_probe_step_m.
    double merge_max_distance_m = 0.28;
    double merge_height_m = 0.01, merge_height_fraction = 0.1;
    double merge_chroma_distance = 0.05, merge_min_brightness_ratio = 0.5;
    double merge_probe_step_m = 0.01;
  };

  OccludedExtent() : OccludedExtent(Config{}) {}
  explicit OccludedExtent(const Config& config) : config_(config) {}

  // The open sides of g (ObjectGeometry::kOpen* bits) as the image sees them.
  std::uint8_t OpenSides(const DepthImageView& image, const TablePlane& plane, const ObjectGeometry& g) const;

  // Whether a and b, both with open sides, are two visible pieces of one object that something in
  // front splits: tops at one height, colours alike, and the camera sees nothing of the gap
  // between them at that height (every probe on the line between the footprints is hidden or
  // has no return, and at least one is hidden).
  bool SameObjectBehind(const DepthImageView& image, const TablePlane& plane, const ObjectGeometry& a,
                        const ObjectGeometry& b) const;

  // Grows the open extents of g that are below the least of class c (the footprint assigned to
  // the class's long and short side as the measurement fits best) to that least extent, moving
  // the centre towards the open side (not at all when both ends of an axis are open). A cylinder
  // class makes g a cylinder of that diameter. Nothing changes without open sides.
  // A box class's geometry must be a box (a cylinder fit's axes are the disc's, not the
  // object's): nothing changes then. AsBox() turns a cylinder fit into its fitted rectangle.
  static void Complete(const ObjectClass& c, ObjectGeometry* g);
  static void AsBox(ObjectGeometry* g);

 private:
  // A probe at the top's height above the plane at base (x, y): -1 no return, 0 seen, 1 hidden
  // (a return in front of it, or outside the image).
  int Probe(const DepthImageView& image, const TablePlane& plane, const Eigen::Vector2d& xy, double top_h) const;
  Config config_;
};

}  // namespace pathformer
