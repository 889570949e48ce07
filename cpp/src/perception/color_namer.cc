#include "pathformer/perception/color_namer.h"

#include <algorithm>
#include <cmath>

namespace pathformer {

void RgbToHsv(double r, double g, double b, double* hue_deg, double* saturation, double* value) {
  const double mx = std::max({r, g, b}), mn = std::min({r, g, b}), d = mx - mn;
  *value = mx;
  *saturation = mx > 1e-9 ? d / mx : 0.0;
  double h = 0.0;
  if (d > 1e-9) {
    if (mx == r) h = 60.0 * std::fmod((g - b) / d + 6.0, 6.0);
    else if (mx == g) h = 60.0 * ((b - r) / d + 2.0);
    else h = 60.0 * ((r - g) / d + 4.0);
  }
  *hue_deg = h;
}

ColorNamer::ColorNamer(const ObjectCatalogue& catalogue, const Config& config) : config_(config) {
  for (size_t i = 0; i < catalogue.colors.size(); ++i) {
    const auto& c = catalogue.colors[i].rgb;
    Ref ref{static_cast<int>(i), 0, 0, 0};
    RgbToHsv(c[0], c[1], c[2], &ref.hue_deg, &ref.saturation, &ref.value);
    if (ref.saturation >= config_.achromatic_max_saturation) {
      chromatic_.push_back(ref);
    } else if (ref.value >= config_.white_min_value) {
      if (white_ < 0) white_ = ref.index;
    } else if (black_ < 0) {
      black_ = ref.index;
    }
  }
}

ColorName ColorNamer::Name(const float rgb[3]) const {
  double h, s, v;
  RgbToHsv(rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0, &h, &s, &v);
  ColorName out;
  if (s < config_.achromatic_max_saturation || chromatic_.empty()) {
    out.index = v >= config_.white_min_value ? white_ : black_;
    // Sure when far from the saturation and value thresholds.
    const double ds = (config_.achromatic_max_saturation - s) / config_.achromatic_max_saturation;
    const double dv = std::abs(v - config_.white_min_value) / 0.2;
    out.confidence = out.index >= 0 ? std::clamp(std::min(ds * 2.0, dv), 0.0, 1.0) : 0.0;
    return out;
  }
  double best = 1e9, second = 1e9;
  for (const Ref& r : chromatic_) {
    double d = std::abs(h - r.hue_deg);
    d = std::min(d, 360.0 - d);
    if (d < best) {
      second = best;
      best = d;
      out.index = r.index;
    } else if (d < second) {
      second = d;
    }
  }
  // Confidence: near the reference hue and clearly nearer to it than to the next one.
  const double near = std::exp(-0.5 * (best / config_.hue_sigma_deg) * (best / config_.hue_sigma_deg));
  const double margin = std::clamp((second - best) / std::max(second, 1e-9), 0.0, 1.0);
  out.confidence = std::clamp(near * (0.5 + 0.5 * margin), 0.0, 1.0);
  return out;
}

}  // namespace pathformer
