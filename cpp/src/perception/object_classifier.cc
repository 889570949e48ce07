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
  if (!PlausiblePart(g, ci)) return 0.0;
  // An open extent (cut off by an occluder) is a lower bound: only exceeding the range costs.
  const bool open[3] = {g.long_open(), g.short_open(), false};
  auto fit = [&](int k, int range) {
    const double v = g.size_m[k];
    const double d = v < r.lo[range] ? (open[k] ? 0.0 : r.lo[range] - v) : (v > r.hi[range] ? v - r.hi[range] : 0.0);
    const double tol = config_.size_tol_m + config_.size_tol_fraction * v;
    return std::exp(-0.5 * (d / tol) * (d / tol));
  };
  double foot = fit(0, 0) * fit(1, 1);
  if (g.open_sides != 0) foot = std::max(foot, fit(0, 1) * fit(1, 0));  // a long side cut below the short one
  s *= foot * fit(2, 2);
  if (color_index >= 0) {
    const auto& p = palette_idx_[ci];
    if (std::find(p.begin(), p.end(), color_index) == p.end()) s *= config_.off_palette;
  }
  return s;
}

bool ObjectClassifier::PlausiblePart(const ObjectGeometry& g, int ci) const {
  if (g.open_sides == 0) return true;
  // A sliver is a part of almost anything: a class is only a candidate when the seen footprint
  // is a fair share of the class's least one.
  const Ranges& r = ranges_[ci];
  return g.size_m.x() * g.size_m.y() >= config_.min_open_area_fraction * r.lo[0] * r.lo[1];
}

double ObjectClassifier::ShapeFactor(const ObjectGeometry& g, ObjectShape cls) const {
  // Box or disc from the hull's fill of its rectangle (a smooth step between the two clusters),
  // so a clear box is never taken for a cup because the cup's size range is narrower.
  const double p_box = 1.0 / (1.0 + std::exp(-(g.hull_fill - config_.hull_box_mid) / config_.hull_box_width));
  // A box seen in part may be cut along any line and look round; a disc cut anywhere never fills
  // its rectangle like a box (a half disc pi/4, a thin cap 2/3), so only the box class is spared.
  const double floor = g.open_sides != 0 && cls == ObjectShape::kBox ? std::max(config_.shape_floor, config_.open_shape_floor)
                                                                      : config_.shape_floor;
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
  if (!PlausiblePart(g, ci)) return 1e-300;
  const bool open[3] = {g.long_open(), g.short_open(), false};
  // The density of measuring extent k given that the class's extent `range` is uniform on
  // [lo, hi]. Closed: measured with Gaussian error, (Phi((hi - v) / sigma) - Phi((lo - v) / sigma)) / (hi - lo).
  // Open: either seen whole after all (weight open_whole_weight) or cut at a uniform fraction of
  // the true extent x (density 1 / x for v <= x), which integrates to ln(hi / max(v, lo)) / (hi - lo).
  auto density = [&](int k, int range) {
    const double v = g.size_m[k];
    const double sigma = config_.sigma_m[k] + config_.sigma_fraction * v;
    const double lo = r.lo[range], hi = r.hi[range];
    const double width = std::max(hi - lo, 1e-4);
    const double whole = 0.5 * (std::erf((hi - v) / (sigma * std::sqrt(2.0))) - std::erf((lo - v) / (sigma * std::sqrt(2.0)))) / width;
    if (!open[k]) return std::max(whole, 1e-300);
    const double cut = v < hi ? std::log(hi / std::max(v, lo)) / width : 0.0;
    const double w = config_.open_whole_weight;
    return std::max(w * whole + (1.0 - w) * cut, 1e-300);
  };
  double foot = density(0, 0) * density(1, 1);
  // With a side open the footprint's orientation against the class is unknown: a long side cut
  // below the short one swaps them. Both assignments, equally likely.
  if (g.open_sides != 0) foot = 0.5 * (foot + density(0, 1) * density(1, 0));
  s *= foot * density(2, 2);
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
