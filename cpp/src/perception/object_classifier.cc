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

ObjectLabel ObjectClassifier::Classify(const ObjectGeometry& g) const {
  ObjectLabel out;
  if (g.has_color) out.color = namer_.Name(g.mean_rgb);
  // An unsure colour name should not veto a class: it only counts when fairly confident.
  const int color_for_score = out.color.confidence >= 0.3 ? out.color.index : -1;
  double best = 0.0, sum = 0.0;
  for (size_t ci = 0; ci < catalogue_.classes.size(); ++ci) {
    const double s = Score(g, static_cast<int>(ci), color_for_score);
    sum += s;
    if (s > best) {
      best = s;
      out.class_index = static_cast<int>(ci);
    }
  }
  if (best < config_.min_score) {
    out.class_index = -1;
    out.confidence = 0.0;
    return out;
  }
  out.confidence = std::clamp((best / sum) * std::sqrt(best), 0.0, 1.0);
  return out;
}

}  // namespace pathformer
