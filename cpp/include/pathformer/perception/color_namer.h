// A colour name for an object's mean colour, from the catalogue's named colours.
//
// Shading scales brightness but keeps hue and saturation, so chromatic colours are matched by hue
// (circular distance) and achromatic ones (low saturation) by value: white or black. The named
// colours' own hue / saturation come from their catalogue RGB, so the names follow objects.json.
#pragma once

#include <string>
#include <vector>

#include "pathformer/perception/object_catalogue.h"

namespace pathformer {

struct ColorName {
  int index = -1;           // into ObjectCatalogue::colors, -1 = none (no colour seen)
  double confidence = 0.0;  // [0, 1]
};

class ColorNamer {
 public:
  struct Config {
    double achromatic_max_saturation = 0.25;  // below: white / black by value
    double white_min_value = 0.45;            // [0, 1]
    double hue_sigma_deg = 18.0;              // confidence falls with hue distance
  };

  explicit ColorNamer(const ObjectCatalogue& catalogue) : ColorNamer(catalogue, Config{}) {}
  ColorNamer(const ObjectCatalogue& catalogue, const Config& config);

  // rgb in [0, 255] (a mean, so not necessarily integers).
  ColorName Name(const float rgb[3]) const;

 private:
  struct Ref {
    int index;
    double hue_deg, saturation, value;
  };
  Config config_;
  std::vector<Ref> chromatic_;
  int white_ = -1, black_ = -1;
};

// Hue in degrees [0, 360), saturation and value in [0, 1] of an RGB triple in [0, 1].
void RgbToHsv(double r, double g, double b, double* hue_deg, double* saturation, double* value);

}  // namespace pathformer
