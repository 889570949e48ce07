#include "pathformer/perception/object_classifier.h"

#include <algorithm>
#include <cmath>

namespace pathformer {

ObjectClassifier::ObjectClassifier(const ObjectCatalogue& catalogue, const Config& config)
    : catalogue_(catalogue), config_(config), namer_(catalogue) {
  for (const ObjectClass& c : catalogue_.classes) {
    Ranges r;
    // The fit reports (long, short, height): the long side ranges over max(x, y), the short over min.
    r.lo[0] = std::max(c.size_min_m[0], c.size_min_m[1]);
    r.hi[0] = std::max(c.size_max_m[0], c.size_max_m[1]);
    r.lo[1] = std::min(c.size_min_m[0], c.size_min_m[1]);
    r.hi[1] = std::min(c.size_max_m[0], c.size_max_m[1]);
    r.lo[2] = c.size_min_m[2];
    r.hi[2] = c.size_max_m[2];
    ranges_.push_back(r);
    std::vector<int> idx;
    for (const std::string& p : c.palette) idx.push_back(catalogue_.FindColor(p));
    palette_idx_.push_back(idx);
  }
}

double ObjectClassifier::Score(const ObjectGeometry& g, int ci, int color_index) const {
  const ObjectClass& c = catalogue_.classes[ci];
  double s = 1.0;
  if (c.shape != g.shape) {
    const bool box_like = (c.shape == ObjectShape::kBox || c.shape == ObjectShape::kContainer) &&
                          (g.shape == ObjectShape::kBox || g.shape == ObjectShape::kContainer);
    s *= box_like ? config_.box_container_mismatch : config_.shape_mismatch;
  }
  const Ranges& r = ranges_[ci];
  for (int k = 0; k < 3; ++k) {
    const double v = g.size_m[k];
    const double d = v < r.lo[k] ? r.lo[k] - v : (v > r.hi[k] ? v - r.hi[k] : 0.0);
    const double tol = config_.size_tol_m + config_.size_tol_fraction * v;
    s *= std::exp(-0.5 * (d / tol) * (d / tol));
  }
  if (color_index >= 0) {
    const auto& p = palette_idx_[ci];
    if (std::find(p.begin(), p.end(), color_index) == p.end()) s *= config_.off_palette;
  }
  return s;
}

double ObjectClassifier::ShapeFactor(const ObjectGeometry& g, ObjectShape cls) const {
  // Box or disc from the hull's fill of its rectangle (a smooth step between the two clusters),
  // so a clear box is never taken for a cup because the cup's size range is narrower.
  const double p_box = 1.0 / (1.0 + std::exp(-(g.hull_fill - config_.hull_box_mid) / config_.hull_box_width));
  const double floor = config_.shape_floor;
  if (g.shape == ObjectShape::kContainer || cls == ObjectShape::kContainer) {
    if (g.shape == cls) return 1.0;
    const bool box_like = cls == ObjectShape::kBox || g.shape == ObjectShape::kBox;
    return box_like ? config_.box_container_mismatch : config_.shape_mismatch;
  }
  if (g.hull_fill < 0.0) return g.shape == cls ? 1.0 : config_.shape_mismatch;  // not from a fit: its shape
  return std::max(cls == ObjectShape::kBox ? p_box : 1.0 - p_box, floor);
}

double ObjectClassifier::Likelihood(const ObjectGeometry& g, int ci, int color_index) const {
  const ObjectClass& c = catalogue_.classes[ci];
  double s = ShapeFactor(g, c.shape);
  const Ranges& r = ranges_[ci];
  for (int k = 0; k < 3; ++k) {
    const double v = g.size_m[k];
    const double sigma = config_.sigma_m[k] + config_.sigma_fraction * v;
    // P(measure v | true extent uniform on [lo, hi]) = (Phi((hi - v) / sigma) - Phi((lo - v) / sigma)) / (hi - lo).
    const double width = std::max(r.hi[k] - r.lo[k], 1e-4);
    const double p = 0.5 * (std::erf((r.hi[k] - v) / (sigma * std::sqrt(2.0))) -
                            std::erf((r.lo[k] - v) / (sigma * std::sqrt(2.0))));
    s *= std::max(p, 1e-300) / width;
  }
  if (color_index >= 0) {
    const auto& p = palette_idx_[ci];
    if (std::find(p.begin(), p.end(), color_index) == p.end()) s *= config_.off_palette;
  }
  return s;
}

ObjectLabel ObjectClassifier::Classify(const ObjectGeometry& g) const {
  ObjectLabel out;
  if (g.has_color) out.color = namer_.Name(g.mean_rgb);
  // An unsure colour name should not veto a class: it only counts when fairly confident.
  const int color_for_score = out.color.confidence >= 0.3 ? out.color.index : -1;
  double best = 0.0, sum = 0.0;
  for (size_t ci = 0; ci < catalogue_.classes.size(); ++ci) {
    const double l = Likelihood(g, static_cast<int>(ci), color_for_score);
    sum += l;
    if (l > best) {
      best = l;
      out.class_index = static_cast<int>(ci);
    }
  }
  const double fit = out.class_index >= 0 ? Score(g, out.class_index, -1) : 0.0;
  if (out.class_index < 0 || !(sum > 0.0) || Score(g, out.class_index, color_for_score) < config_.min_score) {
    out.class_index = -1;
    out.confidence = 0.0;
    return out;
  }
  // Shape is in the posterior, not in the fit: the fit asks whether the sizes are plausible.
  double size_fit = fit;
  if (catalogue_.classes[out.class_index].shape != g.shape) {
    const ObjectClass& c = catalogue_.classes[out.class_index];
    const bool box_like = (c.shape == ObjectShape::kBox || c.shape == ObjectShape::kContainer) &&
                          (g.shape == ObjectShape::kBox || g.shape == ObjectShape::kContainer);
    size_fit /= box_like ? config_.box_container_mismatch : config_.shape_mismatch;
  }
  out.confidence = std::clamp((best / sum) * std::sqrt(std::min(size_fit, 1.0)), 0.0, 1.0);
  return out;
}

}  // namespace pathformer
