// Grounding: which detected object an ObjectRef ("the second red cup from the left", "the can
// nearest the bottle") names. Exactly one object or a status that says why not; never a guess:
//
//   NotFound          "not found: kettle (seen: cup, can)"
//   InvalidArgument   "ambiguous: 2 red cups; say which (e.g. the left one, the one nearest the can)"
//   FailedPrecondition "cannot tell colour: no colour is known for the cup"
//
// A qualifier decides only with a clear margin (GroundingConfig): two cups 5 mm apart are not
// "the left one" and "the right one", two cups of about the same size are not "the big one".
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/tasks/instruction.h"

namespace pathformer {

struct Detection {
  std::string label;
  std::array<double, 3> position_m{{0, 0, 0}};  // bounding-box centre, base frame
  std::array<double, 3> size_m{{0, 0, 0}};      // bounding-box extents
  double confidence = 1.0;
  std::string colour;  // colour name from perception (any of CanonicalColour's words); "" unknown
};

struct GroundingConfig {
  double min_confidence = 0.5;  // detections below are ignored
  // The direction the speaker faces, base frame (x, y): "front" is towards them (-forward),
  // "left" is forward rotated +90 degrees about z. Default: standing behind the arm, facing +x.
  std::array<double, 2> viewer_forward_xy{{1.0, 0.0}};
  double min_gap_m = 0.02;        // a side, ordinal or nearest-to choice needs this margin
  double min_size_ratio = 1.15;   // "the big cup" needs this volume (or height) ratio over the next
};

enum class GroundRole { kPick, kDestination, kAnchor };

// `role` kPick: graspable objects only (never the container). kDestination / kAnchor: any object.
// On success *out points into `detections`.
Status GroundRef(const ObjectRef& ref, const std::vector<Detection>& detections, const GroundingConfig& config,
                 GroundRole role, const Detection** out);

// "red cups", "2 boxes": the phrase used in statuses.
std::string PluralPhrase(const ObjectRef& ref, size_t n);

// Unit vectors (x, y) of the speaker's directions in the base frame.
std::array<double, 2> DirectionXY(Side side, const GroundingConfig& config);

}  // namespace pathformer
