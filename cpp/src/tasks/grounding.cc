#include "pathformer/tasks/grounding.h"

#include <algorithm>
#include <cmath>
#include <functional>

namespace pathformer {
namespace {

std::string Plural(const std::string& noun) {
  if (noun.empty()) return "objects";
  const char last = noun.back();
  if (last == 's' || last == 'x' || (noun.size() > 1 && noun.substr(noun.size() - 2) == "ch")) return noun + "es";
  return noun + "s";
}

std::string Spoken(const ObjectRef& ref) {
  std::string s;
  if (!ref.colour.empty()) s += ref.colour + " ";
  if (ref.size != SizeWord::kNone) s += std::string(SizeName(ref.size)) + " ";
  return s + (ref.label.empty() ? "object" : ref.label);
}

double Volume(const Detection& d) { return d.size_m[0] * d.size_m[1] * d.size_m[2]; }

// The candidates sorted by `key` descending must separate the first from the second by `margin`
// (additive); otherwise the choice is ambiguous.
template <typename Key>
bool PickExtreme(std::vector<const Detection*>* cand, Key key, double margin, bool ratio) {
  std::sort(cand->begin(), cand->end(), [&](const Detection* a, const Detection* b) { return key(*a) > key(*b); });
  if (cand->size() > 1) {
    const double k0 = key(*(*cand)[0]), k1 = key(*(*cand)[1]);
    const bool clear = ratio ? (k1 > 0 ? k0 / k1 >= margin : k0 > 0) : k0 - k1 >= margin;
    if (!clear) return false;
  }
  cand->resize(1);
  return true;
}

}  // namespace

std::array<double, 2> DirectionXY(Side side, const GroundingConfig& c) {
  double fx = c.viewer_forward_xy[0], fy = c.viewer_forward_xy[1];
  const double n = std::hypot(fx, fy);
  if (!(n > 0) || !std::isfinite(n)) {
    fx = 1;
    fy = 0;
  } else {
    fx /= n;
    fy /= n;
  }
  switch (side) {
    case Side::kLeft: return {-fy, fx};
    case Side::kRight: return {fy, -fx};
    case Side::kFront: return {-fx, -fy};
    case Side::kBack: return {fx, fy};
    default: break;
  }
  return {0, 0};
}

std::string PluralPhrase(const ObjectRef& ref, size_t n) {
  std::string s = Spoken(ref);
  return std::to_string(n) + " " + (n == 1 ? s : Plural(s));
}

Status GroundRef(const ObjectRef& ref, const std::vector<Detection>& detections, const GroundingConfig& config,
                 GroundRole role, const Detection** out) {
  std::vector<const Detection*> cand;
  std::string seen;
  for (const Detection& d : detections) {
    if (!(d.confidence >= config.min_confidence)) continue;
    const std::string label = CanonicalLabel(d.label);
    if (role == GroundRole::kPick && label == "container") continue;
    if (!seen.empty()) seen += ", ";
    const std::string colour = CanonicalColour(d.colour);
    seen += (colour.empty() ? "" : colour + " ") + label;
    if (ref.label.empty() || label == ref.label) cand.push_back(&d);
  }
  const std::string seen_note = " (seen: " + (seen.empty() ? std::string("nothing") : seen) + ")";
  if (cand.empty()) return NotFound("not found: " + Spoken(ref) + seen_note);
  // Colour: a detection without a colour may be of any; it stays a candidate, but is never chosen
  // on the strength of a colour it does not report.
  if (!ref.colour.empty()) {
    std::vector<const Detection*> keep;
    for (const Detection* d : cand) {
      const std::string c = CanonicalColour(d->colour);
      if (c.empty() || c == ref.colour) keep.push_back(d);
    }
    if (keep.empty()) return NotFound("not found: " + Spoken(ref) + seen_note);
    cand = keep;
  }
  // The anchor: nearest (or farthest) from another object, which must itself be unique.
  if (!ref.anchor.empty()) {
    const Detection* a = nullptr;
    Status s = GroundRef(ref.anchor[0], detections, config, GroundRole::kAnchor, &a);
    if (!s.ok()) return s;
    cand.erase(std::remove(cand.begin(), cand.end(), a), cand.end());
    if (cand.empty()) return NotFound("not found: a " + Spoken(ref) + " other than the " + Spoken(ref.anchor[0]));
    const double sign = ref.anchor_farthest ? 1.0 : -1.0;
    auto key = [&](const Detection& d) {
      return sign * std::hypot(d.position_m[0] - a->position_m[0], d.position_m[1] - a->position_m[1]);
    };
    if (!PickExtreme(&cand, key, config.min_gap_m, false))
      return InvalidArgument("ambiguous: " + PluralPhrase(ref, 2) + " about as " +
                             (ref.anchor_farthest ? "far from" : "near to") + " the " + Spoken(ref.anchor[0]) +
                             "; say which");
  }
  if (ref.size != SizeWord::kNone && cand.size() > 1) {
    const bool by_height = ref.size == SizeWord::kTall || ref.size == SizeWord::kShort;
    const bool largest = ref.size == SizeWord::kLarge || ref.size == SizeWord::kTall;
    auto key = [&](const Detection& d) {
      const double v = by_height ? d.size_m[2] : Volume(d);
      return largest ? v : (v > 0 ? 1.0 / v : 0.0);
    };
    if (!PickExtreme(&cand, key, config.min_size_ratio, true))
      return InvalidArgument("ambiguous: " + PluralPhrase(ref, cand.size()) + " of about the same size; say which");
  }
  if (ref.side != Side::kNone && (cand.size() > 1 || ref.ordinal != 0)) {
    std::function<double(const Detection&)> key;
    if (ref.side == Side::kNearest || ref.side == Side::kFarthest) {
      const double sign = ref.side == Side::kFarthest ? 1.0 : -1.0;
      key = [sign](const Detection& d) { return sign * std::hypot(d.position_m[0], d.position_m[1]); };
    } else {
      const auto dir = DirectionXY(ref.side, config);
      key = [dir](const Detection& d) { return d.position_m[0] * dir[0] + d.position_m[1] * dir[1]; };
    }
    std::sort(cand.begin(), cand.end(), [&](const Detection* a, const Detection* b) { return key(*a) > key(*b); });
    const int n = static_cast<int>(cand.size());
    const int idx = ref.ordinal > 0 ? ref.ordinal - 1 : ref.ordinal < 0 ? n - 1 : 0;
    if (idx >= n)
      return NotFound("not found: a " + std::string(ref.ordinal == 2 ? "2nd" : ref.ordinal == 3 ? "3rd" : ref.ordinal == 1 ? "1st" : std::to_string(ref.ordinal) + "th") +
                      " " + Spoken(ref) + " (" + PluralPhrase(ref, cand.size()) + " seen)");
    // The chosen one must be clearly apart from its neighbours in that order.
    for (int j : {idx - 1, idx + 1}) {
      if (j < 0 || j >= n) continue;
      if (std::fabs(key(*cand[idx]) - key(*cand[j])) < config.min_gap_m)
        return InvalidArgument("ambiguous: " + PluralPhrase(ref, 2) + " side by side there; say which");
    }
    cand = {cand[idx]};
  }
  if (cand.size() > 1) {
    return InvalidArgument("ambiguous: " + PluralPhrase(ref, cand.size()) +
                           "; say which (e.g. the left one, the one nearest the " +
                           (ref.label == "container" || ref.label.empty() ? std::string("bottle") : std::string("container")) + ")");
  }
  if (!ref.colour.empty() && CanonicalColour(cand[0]->colour).empty())
    return FailedPrecondition("cannot tell colour: no colour is known for the " +
                              (ref.label.empty() ? std::string("object") : ref.label) +
                              "; say which without the colour");
  *out = cand[0];
  return Status::Ok();
}

}  // namespace pathformer
