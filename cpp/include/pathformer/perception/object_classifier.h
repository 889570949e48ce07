// A label for a fitted object from its shape, size and colour, with a confidence.
//
// Each catalogue class scores shape x size x colour: the shape matches or not (a partly seen box
// can look like a container and vice versa, so mismatches are penalised, not excluded); each
// extent scores 1 inside the class's range and falls off as a Gaussian outside it, with a
// tolerance of size_tol_m + size_tol_fraction * extent (the fit's error grows with size); the
// colour scores 1 when the class's palette holds it. The label is the best class; the confidence
// is its share of all scores times its own fit, so an object between two classes, or unlike all,
// comes out unsure. Below min_score the label is "unknown".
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
  };

  explicit ObjectClassifier(const ObjectCatalogue& catalogue) : ObjectClassifier(catalogue, Config{}) {}
  ObjectClassifier(const ObjectCatalogue& catalogue, const Config& config);

  ObjectLabel Classify(const ObjectGeometry& g) const;
  // The score of one class (for tests and the tracker's tie-breaks).
  double Score(const ObjectGeometry& g, int class_index, int color_index) const;

  const ObjectCatalogue& catalogue() const { return catalogue_; }

 private:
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
