// A label for a fitted object from its shape, size and colour, with a confidence.
//
// The label is the class of highest posterior (equal priors): the likelihood of the measured
// extents given the class (each extent uniform over the class's range, measured with Gaussian
// error sigma_m + sigma_fraction * extent, so a narrow range that holds the measurement beats a
// wide one), times a shape factor (box or disc from how much of its rectangle the footprint's hull
// fills, graded, never zero: a small box with noisy corners can look round; a partly seen box like
// a container) and a colour factor (off the class's palette). The confidence is that posterior times the square root of the class's
// tolerant size fit (Score: 1 inside the ranges, a Gaussian fall-off with size_tol_m +
// size_tol_fraction * extent outside), so an object between two classes, or unlike all (a merged
// blob), comes out unsure. A best Score below min_score is "unknown". A footprint extent across an
// open side (seen in part: occluded_extent.h) is a lower bound, in both likelihood and Score.
#pragma once

#include <string>
#include <vector>

#include "pathformer/perception/color_namer.h"
#include "pathformer/perception/object_catalogue.h"
#include "pathformer/perception/object_fit.h"

namespace pathformer {

struct ObjectLabel {
  int class_index = -1;      // into ObjectCatalogue::classes, -1 = unknown
  double confidence = 0.0;   // [0, 1]
  ColorName color;
};

class ObjectClassifier {
 public:
  struct Config {
    double size_tol_m = 0.006;
    double size_tol_fraction = 0.08;
    double shape_mismatch = 0.12;      // score factor for a different shape
    double box_container_mismatch = 0.3;
    double off_palette = 0.35;         // score factor for a colour the class never wears
    double min_score = 0.02;
    // Measurement error of the fit's extents (footprint long, short; height), for the posterior.
    // On the twin's rendered frames the footprint errs by about +-4 mm and the height by 1-3 mm
    // (bench perception: size_error_mm p05-p95).
    double sigma_m[3] = {0.003, 0.003, 0.002};
    double sigma_fraction = 0.03;
    // Box or cylinder in the posterior: P(box) is a logistic step in ObjectGeometry::hull_fill
    // (rendered frames: cylinders 0.79-0.86, boxes 0.94-1.0), never below shape_floor.
    double hull_box_mid = 0.895, hull_box_width = 0.02, shape_floor = 0.02;
    // An extent across an open side (ObjectGeometry::open_sides: something in front may have cut
    // it) is whole after all with this weight, else a lower bound on the class's extent.
    double open_whole_weight = 0.5;
    // and the class is a candidate only when the seen footprint covers at least this share of
    // the class's least footprint (a sliver by a container's wall is no book).
    double min_open_area_fraction = 0.25;
    double open_shape_floor = 0.2;  // the box class's shape_floor for such a footprint (a cut box can look round)
  };

  explicit ObjectClassifier(const ObjectCatalogue& catalogue) : ObjectClassifier(catalogue, Config{}) {}
  ObjectClassifier(const ObjectCatalogue& catalogue, const Config& config);

  ObjectLabel Classify(const ObjectGeometry& g) const;
  // The tolerant score of one class (shape x size x colour; for the unknown test and tests).
  double Score(const ObjectGeometry& g, int class_index, int color_index) const;
  // The (unnormalised) likelihood of the measurement given the class, for the posterior.
  double Likelihood(const ObjectGeometry& g, int class_index, int color_index) const;

  const ObjectCatalogue& catalogue() const { return catalogue_; }

 private:
  double ShapeFactor(const ObjectGeometry& g, ObjectShape class_shape) const;
  bool PlausiblePart(const ObjectGeometry& g, int class_index) const;
  const ObjectCatalogue& catalogue_;
  Config config_;
  ColorNamer namer_;
  // Per class: sorted footprint ranges (long side, short side) and height, for the fit's convention.
  struct Ranges {
    double lo[3], hi[3];
  };
  std::vector<Ranges> ranges_;
  std::vector<std::vector<int>> palette_idx_;
};

}  // namespace pathformer
