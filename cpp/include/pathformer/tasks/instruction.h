// Language instructions in the paper's form, parsed into the task graph ("what" grid).
//
//   "reach 200 -230 5"                         reach a millimetre target (base frame)
//   "pickup smartphone > place in container"   pick an object, then place it into the container
//   "pick cup > place on table"                place on a free table spot near the start
//   "pickup an object"                         only when exactly one graspable object is seen
// Steps are separated by '>'. Parsing is pure text; grounding on detections is separate
// (task_builder.h), so an unknown object or an ambiguous reference is reported, never guessed.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pathformer/common/status.h"

namespace pathformer {

enum class PrimitiveKind { kReach, kPick, kPlace };

struct Primitive {
  PrimitiveKind kind = PrimitiveKind::kReach;
  std::array<double, 3> target_m{{0, 0, 0}};  // kReach, or kPlace with `at_target`
  std::string object;        // kPick: canonical label, or "" for "an object"
  std::string destination;   // kPlace: "container", "table", or an object label to place onto/into
  bool at_target = false;    // kPlace "at X Y Z" (mm)
};

struct Instruction {
  std::string text;
  std::vector<Primitive> steps;
  // "reach" | "pick" | "place" | "pick_place": the task-graph type the model was trained on.
  std::string task_type() const;
};

// Canonical label for a user word ("phone" -> "smartphone", "bin" -> "container", "mug" -> "cup").
std::string CanonicalLabel(const std::string& word);

// Parses `text`. Errors (kInvalidArgument) name what was not understood.
Status ParseInstruction(const std::string& text, Instruction* out);

}  // namespace pathformer
