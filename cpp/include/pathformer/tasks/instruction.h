// Language instructions, parsed into the task graph ("what" grid). The paper's form and the way
// people write them (grammar, synonyms and statuses: docs/language.md):
//
//   "reach 200 -230 5"                              a millimetre target (base frame)
//   "reach x 200 mm y -230 mm z 5 mm", "move to 0.2 -0.23 0.005 m", "move 20 cm forward"
//   "pickup smartphone > place in container"        the paper's form; steps split at '>'
//   "put the phone in the box"                      pick, then place into the container
//   "pick up the red cup and place it in the container"
//   "place the can next to the bottle", "move the book to the left of the kettle"
//   "pick the second can from the front", "the cup nearest the bottle", "the left cup"
//
// Parsing is pure text; grounding on detections is separate (grounding.h, task_builder.h), so an
// unknown object or an ambiguous reference is reported there, never guessed. Text the grammar
// does not cover is refused with the words it could not place.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/tasks/vocabulary.h"

namespace pathformer {

enum class PrimitiveKind { kReach, kPick, kPlace };

constexpr double kMaxToolTiltRad = 0.7854;  // 45 deg: a tilted reach (calibration views), no more

// Directions are the speaker's (TaskBuilderConfig::viewer_forward_xy): front is towards the
// speaker, back away from them, left / right as they see it. kNearest / kFarthest: from the robot.
enum class Side { kNone, kLeft, kRight, kFront, kBack, kNearest, kFarthest };

// A reference to one object, as said: "the second red cup from the left", "the can nearest the bottle".
struct ObjectRef {
  std::string label;                // scene label; "" = any graspable object ("an object")
  std::string colour;               // canonical colour name; "" = none said
  SizeWord size = SizeWord::kNone;  // "the big cup": the largest of the candidates
  Side side = Side::kNone;          // without ordinal: the extreme one ("the left cup")
  int ordinal = 0;                  // > 0: n-th along `side` ("second from the front"); -1: last
  bool anchor_farthest = false;     // with anchor: farthest from it instead of nearest
  std::vector<ObjectRef> anchor;    // none or one: "nearest the bottle", "farthest from the kettle"
};

enum class PlaceRelation { kOn, kIn, kAt, kNextTo, kLeftOf, kRightOf, kInFrontOf, kBehind };

struct Primitive {
  PrimitiveKind kind = PrimitiveKind::kReach;
  // kReach: the base-frame target, metres; with `relative` an offset (forward, left, up) in the
  // speaker's frame from where the TCP is. kPlace kAt: the base-frame spot, metres.
  std::array<double, 3> target_m{{0, 0, 0}};
  bool relative = false;
  // kReach, absolute targets only ("reach 300 0 250 tilt 20 -10", degrees): the tool is turned
  // from pointing straight down by tool_tilt_rad[0] about the base x axis, then tool_tilt_rad[1]
  // about the base y axis, about the TCP (it stays at the target). |tilt| <= kMaxToolTiltRad.
  std::array<double, 2> tool_tilt_rad{{0, 0}};
  std::string object;        // kPick: what.label ("" for "an object")
  ObjectRef what;            // kPick: the object with its qualifiers
  // kPlace: "container", "table", "target" (kAt), an object label to place onto / into, or
  // "table" for the spatial relations (a table spot beside `where`).
  std::string destination;
  PlaceRelation relation = PlaceRelation::kOn;
  ObjectRef where;           // kPlace: the destination object or the relation's reference object
  bool at_target = false;    // kPlace kAt
};

struct Instruction {
  std::string text;
  std::vector<Primitive> steps;
  // "reach" | "pick" | "place" | "pick_place": the task-graph type the model was trained on.
  std::string task_type() const;
};

// Canonical label for a user word ("phone" -> "smartphone", "bin" -> "container", "mug" -> "cup");
// a word that names no class is returned lower-cased and trimmed.
std::string CanonicalLabel(const std::string& word);

// Parses `text`. Errors (kInvalidArgument) name what was not understood.
Status ParseInstruction(const std::string& text, Instruction* out);

// A one-line canonical form of the parse, e.g. "pick(cup[red][2 from left]) > place(in container)"
// or "reach(200,-230,5)" (millimetres); the phrasing table (tests/data/phrasings.tsv) uses it.
std::string DescribeInstruction(const Instruction& ins);
std::string DescribeRef(const ObjectRef& ref);

}  // namespace pathformer
