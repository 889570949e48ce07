#include "pathformer/tasks/instruction.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

namespace pathformer {
namespace {

using Words = std::vector<std::string>;

constexpr double kMaxCoordinateM = 10.0;  // anything farther is a typo, not a target

bool In(const std::string& w, std::initializer_list<const char*> set) {
  for (const char* s : set)
    if (w == s) return true;
  return false;
}

bool IsPickVerb(const std::string& w) { return In(w, {"pick", "pickup", "grab", "grasp", "take", "lift", "get"}); }
bool IsPlaceVerb(const std::string& w) { return In(w, {"place", "put", "drop", "set", "lay", "leave"}); }
bool IsMoveVerb(const std::string& w) { return In(w, {"move", "bring", "carry", "transfer", "shift", "relocate"}); }
bool IsReachVerb(const std::string& w) { return In(w, {"reach", "goto", "go"}); }
bool IsVerb(const std::string& w) { return IsPickVerb(w) || IsPlaceVerb(w) || IsMoveVerb(w) || IsReachVerb(w); }
bool IsPolite(const std::string& w) { return In(w, {"please", "kindly", "now", "then"}); }
bool IsDeterminer(const std::string& w) { return In(w, {"the", "a", "an", "this", "that"}); }
bool IsAnyObject(const std::string& w) { return In(w, {"object", "thing", "item", "something", "anything"}); }

Side SideOf(const std::string& w) {
  if (In(w, {"left", "leftmost"})) return Side::kLeft;
  if (In(w, {"right", "rightmost"})) return Side::kRight;
  if (In(w, {"front", "frontmost"})) return Side::kFront;
  if (In(w, {"back", "rear", "backmost", "rearmost"})) return Side::kBack;
  if (In(w, {"nearest", "closest"})) return Side::kNearest;
  if (In(w, {"farthest", "furthest"})) return Side::kFarthest;
  return Side::kNone;
}

const char* SideName(Side s) {
  switch (s) {
    case Side::kLeft: return "left";
    case Side::kRight: return "right";
    case Side::kFront: return "front";
    case Side::kBack: return "back";
    case Side::kNearest: return "nearest";
    case Side::kFarthest: return "farthest";
    case Side::kNone: break;
  }
  return "";
}

std::string Join(const Words& w, size_t from, size_t to) {
  std::string s;
  for (size_t i = from; i < to && i < w.size(); ++i) s += (s.empty() ? "" : " ") + w[i];
  return s;
}

// One step's words, consumed left to right. Errors carry the step's text.
class StepParser {
 public:
  explicit StepParser(Words w) : w_(std::move(w)), text_(Join(w_, 0, w_.size())) {}

  Status Parse(std::vector<Primitive>* out);

 private:
  bool AtEnd() const { return i_ >= w_.size(); }
  const std::string& Peek(size_t k = 0) const {
    static const std::string kEmpty;
    return i_ + k < w_.size() ? w_[i_ + k] : kEmpty;
  }
  bool Accept(const char* word) {
    if (Peek() != word) return false;
    ++i_;
    return true;
  }
  Status Error(const std::string& what) const { return InvalidArgument("'" + text_ + "': " + what); }

  Status ParseReach(Primitive* p);
  Status ParseRelative(Primitive* p);
  // A noun phrase; `prep_anchor`: "next to / beside / by / near X" qualifies it (a pick's object)
  // instead of ending it (a place's object, whose destination follows).
  Status ParseRef(bool prep_anchor, bool container_sense, bool allow_qualifiers, ObjectRef* ref);
  Status ParseDestination(bool after_move, Primitive* p);
  Status ParseCoordinates(std::array<double, 3>* target_m);

  Words w_;
  std::string text_;
  size_t i_ = 0;
  std::string verb_;
};

Status StepParser::Parse(std::vector<Primitive>* out) {
  while (!AtEnd() && IsPolite(Peek())) ++i_;
  if (In(Peek(), {"could", "can", "would", "will"}) && Peek(1) == "you") i_ += 2;
  while (!AtEnd() && IsPolite(Peek())) ++i_;
  // Trailing courtesy.
  while (!w_.empty() && In(w_.back(), {"please", "thanks", "now"})) w_.pop_back();
  if (w_.size() >= 2 && w_[w_.size() - 2] == "for" && w_.back() == "me") w_.resize(w_.size() - 2);
  if (w_.size() >= 2 && w_[w_.size() - 2] == "thank" && w_.back() == "you") w_.resize(w_.size() - 2);
  if (AtEnd()) return Error("no action given");
  const std::string verb = w_[i_++];
  verb_ = verb;
  Primitive p;
  if (IsReachVerb(verb) || (IsMoveVerb(verb) && verb == "move" &&
                            (Peek() == "to" || Peek() == "by" || In(Peek(), {"x", "y", "z"}) ||
                             ParseDecimal(Peek(), &p.target_m[0]) ||
                             In(Peek(), {"up", "down", "left", "right", "forward", "forwards", "ahead", "back",
                                         "backward", "backwards", "upward", "upwards", "downward", "downwards"}) ||
                             (Peek() == "the" && In(Peek(1), {"arm", "tcp", "gripper", "hand", "tool"}))))) {
    if (verb == "go" && !Accept("to")) return Error("go where? ('go to X Y Z')");
    Status s = ParseReach(&p);
    if (!s.ok()) return s;
    out->push_back(p);
    return Status::Ok();
  }
  if (IsPickVerb(verb)) {
    Accept("up");
    ObjectRef ref;
    Status s = ParseRef(/*prep_anchor=*/true, /*container_sense=*/false, true, &ref);
    if (!s.ok()) return s;
    if (!AtEnd()) {
      // "take the cube to the bin": a pick with a destination is a pick-and-place.
      if (!(verb == "take" && Peek() == "to"))
        return Error("did not understand '" + Join(w_, i_, w_.size()) + "' after the object");
    }
    p.kind = PrimitiveKind::kPick;
    p.what = ref;
    p.object = ref.label;
    out->push_back(p);
    if (!AtEnd()) {
      Primitive place;
      place.kind = PrimitiveKind::kPlace;
      if (Status d = ParseDestination(/*after_move=*/true, &place); !d.ok()) return d;
      out->push_back(place);
    }
    return Status::Ok();
  }
  if (IsPlaceVerb(verb) || IsMoveVerb(verb)) {
    if (verb == "put" || verb == "set" || verb == "lay") Accept("down");
    Primitive place;
    place.kind = PrimitiveKind::kPlace;
    bool held = false;
    if (Peek() == "it" || Peek() == "that" || Peek() == "this") {
      ++i_;
      held = true;
    } else if (AtEnd() || In(Peek(), {"in", "into", "inside", "on", "onto", "at", "down", "next", "beside",
                                       "by", "near", "behind", "to", "left", "right"})) {
      held = true;  // "place in container": the paper's place-only form
      if (AtEnd()) return Error("place where? ('in container', 'on table', 'next to the bottle', 'at X Y Z')");
    }
    if (!held) {
      ObjectRef ref;
      Status s = ParseRef(/*prep_anchor=*/false, /*container_sense=*/false, true, &ref);
      if (!s.ok()) return s;
      Primitive pick;
      pick.kind = PrimitiveKind::kPick;
      pick.what = ref;
      pick.object = ref.label;
      out->push_back(pick);
    }
    if (AtEnd()) return Error("place where? ('in container', 'on table', 'next to the bottle', 'at X Y Z')");
    if (Status d = ParseDestination(IsMoveVerb(verb), &place); !d.ok()) return d;
    out->push_back(place);
    return Status::Ok();
  }
  return Error("unknown action '" + verb + "' (reach, pick up, place, put, move)");
}

// "X Y Z [unit]", "X unit Y unit Z unit", "x X [unit] y Y [unit] z Z [unit]" in any order.
// Without a unit, millimetres (the paper's form).
Status StepParser::ParseCoordinates(std::array<double, 3>* target_m) {
  const std::string how = "expected x y z, e.g. '200 -230 5' (mm), 'x 200 mm y -230 mm z 5 mm' or '0.2 -0.23 0.005 m'";
  double v[3] = {0, 0, 0}, unit[3] = {0, 0, 0};
  bool seen[3] = {false, false, false};
  int n = 0;
  bool tagged = false;
  while (!AtEnd() && n < 4) {
    int axis = -1;
    if (In(Peek(), {"x", "y", "z"})) {
      axis = Peek()[0] - 'x';
      tagged = true;
      ++i_;
    } else if (tagged) {
      return Error("'" + Peek() + "' where an axis (x, y or z) was expected");
    }
    double d;
    if (!ParseDecimal(Peek(), &d)) {
      if (AtEnd()) break;
      if (n == 3 && !tagged) break;
      if (n > 0 && !tagged && UnitToMetres(Peek()) == 0 && std::isalpha(static_cast<unsigned char>(Peek()[0])) &&
          n == 3)
        break;
      return Error((AtEnd() ? std::string("missing number") : "'" + Peek() + "' is not a number") + ": " + how);
    }
    ++i_;
    if (axis < 0) axis = n;
    if (axis > 2) return Error("more than three coordinates: " + how);
    if (seen[axis]) return Error(std::string("the ") + static_cast<char>('x' + axis) + " coordinate is given twice");
    seen[axis] = true;
    v[axis] = d;
    ++n;
    Accept(",");
    if (!AtEnd() && UnitToMetres(Peek()) > 0) {
      unit[axis] = UnitToMetres(Peek());
      ++i_;
      Accept(",");
    } else if (!AtEnd() && std::isalpha(static_cast<unsigned char>(Peek()[0])) && !In(Peek(), {"x", "y", "z", "tilt"})) {
      return Error("unknown unit '" + Peek() + "' (mm, cm, m)");
    }
    if (n == 3 && !tagged) break;
  }
  for (int k = 0; k < 3; ++k)
    if (!seen[k]) return Error(std::string("no ") + static_cast<char>('x' + k) + " coordinate: " + how);
  // A unit on the last number only applies to all three ("0.2 -0.23 0.005 m").
  if (!tagged && unit[2] > 0 && unit[0] == 0 && unit[1] == 0) unit[0] = unit[1] = unit[2];
  const bool any_unit = unit[0] > 0 || unit[1] > 0 || unit[2] > 0;
  for (int k = 0; k < 3; ++k) {
    if (unit[k] == 0) {
      if (any_unit) return Error("give a unit for every number, or one after the last");
      unit[k] = 1e-3;
    }
    const double m = v[k] * unit[k];
    if (!std::isfinite(m) || std::fabs(m) > kMaxCoordinateM) return Error("coordinate out of range: " + how);
    (*target_m)[k] = m;
  }
  return Status::Ok();
}

Status StepParser::ParseReach(Primitive* p) {
  p->kind = PrimitiveKind::kReach;
  if (Peek() == "the" && In(Peek(1), {"arm", "tcp", "gripper", "hand", "tool"})) i_ += 2;
  // A direction word anywhere ("move 20 cm forward", "move up 5 cm") makes it a relative move;
  // coordinates never contain one.
  bool direction = false;
  for (size_t k = i_; k < w_.size(); ++k)
    direction = direction || In(w_[k], {"up", "down", "left", "right", "forward", "forwards", "ahead", "back",
                                        "backward", "backwards", "upward", "upwards", "downward", "downwards"});
  const bool by = Accept("by");
  if (by || (!Accept("to") && (direction || (verb_ == "move" && ParseDecimal(Peek(), &p->target_m[0]) && w_.size() - i_ <= 2))))
    return ParseRelative(p);
  p->target_m = {0, 0, 0};
  Status s = ParseCoordinates(&p->target_m);
  if (!s.ok()) return s;
  if (Accept("tilt")) {  // "tilt A B": degrees about the base x, then y axis
    for (int k = 0; k < 2; ++k) {
      double deg = 0;
      if (AtEnd() || !ParseDecimal(Peek(), &deg)) return Error("tilt needs two angles in degrees ('tilt 20 -10')");
      ++i_;
      Accept("deg");
      const double rad = deg * 3.14159265358979323846 / 180.0;
      if (!std::isfinite(rad) || std::fabs(rad) > kMaxToolTiltRad + 1e-12) return Error("tilt out of range (at most 45 deg)");
      p->tool_tilt_rad[k] = rad;
    }
  }
  if (!AtEnd()) return Error("did not understand '" + Join(w_, i_, w_.size()) + "' after the target");
  return Status::Ok();
}

// "move 20 cm forward", "move up 5 cm", "move left 30 mm": an offset in the speaker's frame.
Status StepParser::ParseRelative(Primitive* p) {
  p->relative = true;
  p->target_m = {0, 0, 0};
  int axis = -1;
  double sign = 1, dist = 0, unit = 0;
  bool have_dist = false;
  auto direction = [&](const std::string& w) {
    if (In(w, {"forward", "forwards", "ahead"})) return std::pair{0, 1.0};
    if (In(w, {"back", "backward", "backwards"})) return std::pair{0, -1.0};
    if (w == "left") return std::pair{1, 1.0};
    if (w == "right") return std::pair{1, -1.0};
    if (In(w, {"up", "upward", "upwards"})) return std::pair{2, 1.0};
    if (In(w, {"down", "downward", "downwards"})) return std::pair{2, -1.0};
    return std::pair{-1, 0.0};
  };
  while (!AtEnd()) {
    if (const auto [a, sg] = direction(Peek()); a >= 0) {
      if (axis >= 0) return Error("one direction per move ('move 20 mm up')");
      axis = a;
      sign = sg;
      ++i_;
    } else if (double d; ParseDecimal(Peek(), &d)) {
      if (have_dist) return Error("one distance per move ('move 20 mm up')");
      dist = d;
      have_dist = true;
      ++i_;
      if (UnitToMetres(Peek()) > 0) unit = UnitToMetres(w_[i_++]);
    } else {
      return Error("did not understand '" + Peek() + "' in a move ('move 20 mm up')");
    }
  }
  if (axis < 0) return Error("move in which direction? (forward, back, left, right, up, down)");
  if (!have_dist) return Error("how far? ('move 20 mm " + std::string(axis == 2 ? (sign > 0 ? "up" : "down") : "forward") + "')");
  if (unit == 0) unit = 1e-3;
  const double m = sign * dist * unit;
  if (!std::isfinite(m) || std::fabs(m) > kMaxCoordinateM) return Error("move distance out of range");
  p->target_m[axis] = m;
  return Status::Ok();
}

Status StepParser::ParseRef(bool prep_anchor, bool container_sense, bool allow_qualifiers, ObjectRef* ref) {
  const size_t start = i_;
  while (IsDeterminer(Peek())) ++i_;
  std::string ordinal_word;
  std::vector<std::string> unknown;
  // Pre-modifiers: ordinal, colour, size, side.
  while (!AtEnd()) {
    const std::string& w = Peek();
    size_t n = 0;
    if (!MatchNoun(w_, i_, container_sense, &n).empty() || IsAnyObject(w)) break;
    if (int o = OrdinalOf(w); o != 0 && allow_qualifiers) {
      ref->ordinal = o;
      ordinal_word = w;
    } else if (w == "zeroth" || w == "0th") {
      return Error("'" + w + "': counting starts at first");
    } else if (!CanonicalColour(w).empty()) {
      ref->colour = CanonicalColour(w);
    } else if (SizeOf(w) != SizeWord::kNone) {
      ref->size = SizeOf(w);
    } else if (SideOf(w) != Side::kNone && allow_qualifiers) {
      ref->side = SideOf(w);
    } else if (IsVerb(w) || In(w, {"in", "into", "inside", "on", "onto", "at", "to", "and", "next", "beside", "by",
                                   "near", "behind", "from", "of", ",", "down"})) {
      break;
    } else {
      unknown.push_back(w);
    }
    ++i_;
  }
  size_t n = 0;
  const std::string label = MatchNoun(w_, i_, container_sense, &n);
  if (!label.empty()) {
    if (!unknown.empty())
      return Error("unknown word '" + unknown[0] + "' before '" + Join(w_, i_, i_ + n) + "'");
    ref->label = label;
    i_ += n;
  } else if (IsAnyObject(Peek())) {
    if (!unknown.empty()) return Error("unknown word '" + unknown[0] + "'");
    ref->label = "";
    ++i_;
  } else if (!unknown.empty()) {
    // Words that name no class we know: kept as the label, so grounding reports "not found".
    std::string l;
    for (const std::string& u : unknown) l += (l.empty() ? "" : " ") + u;
    ref->label = l;
  } else {
    const std::string said = Join(w_, start, i_);
    return Error("which object? " + (said.empty() ? std::string("(no object named)") : "('" + said + "' names no object)"));
  }
  // Post-modifiers.
  while (!AtEnd() && allow_qualifiers) {
    const std::string& w = Peek();
    if ((w == "on" || w == "at" || w == "in") && (Peek(1) == "the" || SideOf(Peek(1)) != Side::kNone || Peek(1) == "far")) {
      size_t k = 1;
      if (Peek(k) == "the") ++k;
      if (Peek(k) == "far") ++k;
      const Side s = SideOf(Peek(k));
      if (s == Side::kNone || s == Side::kNearest || s == Side::kFarthest || Peek(k + 1) == "of") break;
      if (w == "in" && s != Side::kFront && s != Side::kBack) break;
      ref->side = s;
      i_ += k + 1;
    } else if (w == "in" && Peek(1) == "front" && Peek(2) != "of") {
      ref->side = Side::kFront;
      i_ += 2;
    } else if (w == "from" && ref->ordinal != 0) {
      size_t k = 1;
      if (Peek(k) == "the") ++k;
      const Side s = SideOf(Peek(k));
      if (s == Side::kNone || s == Side::kNearest || s == Side::kFarthest)
        return Error("'" + ordinal_word + "' from where? (from the left, right, front or back)");
      ref->side = s;
      i_ += k + 1;
    } else if (In(w, {"nearest", "closest", "farthest", "furthest"}) ||
               (prep_anchor && In(w, {"next", "beside", "by", "near"}))) {
      ref->anchor_farthest = In(w, {"farthest", "furthest"});
      ++i_;
      if (w == "next" && !Accept("to")) return Error("'next' to what?");
      if (!Accept("to")) Accept("from");
      if (AtEnd()) return Error(w + " what? (e.g. 'the cup nearest the bottle')");
      ObjectRef anchor;
      Status s = ParseRef(prep_anchor, /*container_sense=*/false, /*allow_qualifiers=*/false, &anchor);
      if (!s.ok()) return s;
      if (anchor.label.empty()) return Error("'" + w + "' which object?");
      ref->anchor = {anchor};
    } else {
      break;
    }
  }
  if (ref->ordinal != 0 && (ref->side == Side::kNone || ref->side == Side::kNearest || ref->side == Side::kFarthest))
    return Error("'" + ordinal_word + "' from where? (from the left, right, front or back)");
  return Status::Ok();
}

Status StepParser::ParseDestination(bool after_move, Primitive* p) {
  Accept("down");
  if (AtEnd()) {  // "put it down": on the table
    p->destination = "table";
    p->relation = PlaceRelation::kOn;
    return Status::Ok();
  }
  const size_t start = i_;
  auto relation_ref = [&](PlaceRelation r, const char* what) -> Status {
    if (AtEnd()) return Error(std::string("place ") + what + " what?");
    ObjectRef ref;
    Status s = ParseRef(/*prep_anchor=*/false, r == PlaceRelation::kIn, /*allow_qualifiers=*/false, &ref);
    if (!s.ok()) return s;
    if (ref.label.empty()) return Error(std::string("place ") + what + " which object?");
    p->relation = r;
    p->where = ref;
    if (r == PlaceRelation::kIn || r == PlaceRelation::kOn) {
      p->destination = ref.label;
    } else {
      p->destination = "table";
    }
    return Status::Ok();
  };
  const bool to = Accept("to");
  Status s;
  size_t k = 0;
  if (Peek(k) == "the") ++k;
  if (In(Peek(k), {"left", "right"}) && (Peek(k + 1) == "of" || (Peek(k + 1) == "side" && Peek(k + 2) == "of"))) {
    // "(to | on) the left of", "left of", "the right side of"
    const bool left = Peek(k) == "left";
    i_ += k + (Peek(k + 1) == "side" ? 3 : 2);
    s = relation_ref(left ? PlaceRelation::kLeftOf : PlaceRelation::kRightOf, left ? "left of" : "right of");
  } else if (Peek() == "on" && (Peek(1) == "the" ? In(Peek(2), {"left", "right"}) : In(Peek(1), {"left", "right"}))) {
    i_ += Peek(1) == "the" ? 2 : 1;
    const bool left = Accept("left");
    if (!left) Accept("right");
    Accept("side");
    if (!Accept("of")) return Error("'on the " + std::string(left ? "left" : "right") + "' of what?");
    s = relation_ref(left ? PlaceRelation::kLeftOf : PlaceRelation::kRightOf, left ? "left of" : "right of");
  } else if ((Peek() == "in" && Peek(1) == "front" && Peek(2) == "of") || (Peek() == "front" && Peek(1) == "of")) {
    i_ += Peek() == "in" ? 3 : 2;
    s = relation_ref(PlaceRelation::kInFrontOf, "in front of");
  } else if (Peek() == "the" && Peek(1) == "front" && Peek(2) == "of") {
    i_ += 3;
    s = relation_ref(PlaceRelation::kInFrontOf, "in front of");
  } else if (Accept("behind") || (Peek() == "at" && Peek(1) == "the" && Peek(2) == "back" && Peek(3) == "of" && (i_ += 4))) {
    s = relation_ref(PlaceRelation::kBehind, "behind");
  } else if (Accept("next")) {
    if (!Accept("to")) return Error("'next' to what?");
    s = relation_ref(PlaceRelation::kNextTo, "next to");
  } else if (Accept("beside") || Accept("by") || Accept("near") || Accept("alongside")) {
    s = relation_ref(PlaceRelation::kNextTo, "next to");
  } else if (Accept("in") || Accept("into") || Accept("inside")) {
    Accept("of");
    s = relation_ref(PlaceRelation::kIn, "in");
  } else if (Accept("on") || Accept("onto") || (Peek() == "on" && Peek(1) == "top")) {
    if (Peek() == "top" && Peek(1) == "of") i_ += 2;
    s = relation_ref(PlaceRelation::kOn, "on");
  } else if (Accept("at") || (to && (ParseDecimal(Peek(), &p->target_m[0]) || In(Peek(), {"x", "y", "z"})))) {
    s = ParseCoordinates(&p->target_m);
    if (s.ok()) {
      p->at_target = true;
      p->relation = PlaceRelation::kAt;
      p->destination = "target";
    }
  } else if (to && after_move) {
    // "move the can to the container" / "bring the phone to the box": into a container, onto the
    // table; anything else is not a place we can name.
    ObjectRef ref;
    s = ParseRef(false, /*container_sense=*/true, false, &ref);
    if (s.ok() && ref.label != "container" && ref.label != "table")
      return Error("move it to the " + ref.label + ": say in, on, next to, left of, right of, in front of or behind");
    if (s.ok()) {
      p->relation = ref.label == "container" ? PlaceRelation::kIn : PlaceRelation::kOn;
      p->where = ref;
      p->destination = ref.label;
    }
  } else {
    return Error("place where? ('" + Join(w_, start, w_.size()) +
                 "': say in, on, next to, left of, right of, in front of, behind or at X Y Z)");
  }
  if (!s.ok()) return s;
  if (!AtEnd()) return Error("did not understand '" + Join(w_, i_, w_.size()) + "' after the destination");
  return Status::Ok();
}

// Splits the token stream into steps: at '>' ';' '.', at "and" / "then", and at ',' before a verb
// (a ',' elsewhere separates coordinates). Empty steps are refused except after a final '.'.
Status SplitSteps(const Words& tokens, const std::string& text, std::vector<Words>* steps) {
  Words cur;
  bool hard = false;  // the last boundary was a '>' (an empty step after it is an error)
  auto close = [&](bool explicit_sep) -> Status {
    if (cur.empty()) {
      if (explicit_sep || hard) return InvalidArgument("empty step in instruction '" + text + "'");
    } else {
      steps->push_back(cur);
      cur.clear();
    }
    return Status::Ok();
  };
  for (size_t i = 0; i < tokens.size(); ++i) {
    const std::string& t = tokens[i];
    if (t == ">" || t == ";") {
      if (Status s = close(true); !s.ok()) return s;
      hard = true;
    } else if (t == ".") {
      if (!cur.empty()) steps->push_back(cur);
      cur.clear();
    } else if (t == "and" || t == "then" || (t == "," && i + 1 < tokens.size() &&
                                             (IsVerb(tokens[i + 1]) || tokens[i + 1] == "then" || tokens[i + 1] == "and"))) {
      if (!cur.empty()) {
        steps->push_back(cur);
        cur.clear();
      }
      hard = false;
    } else {
      cur.push_back(t);
      hard = false;
    }
  }
  if (hard && cur.empty()) return InvalidArgument("empty step in instruction '" + text + "'");
  if (!cur.empty()) steps->push_back(cur);
  return Status::Ok();
}

std::string Mm(double m) {
  char buf[32];
  const double mm = std::round(m * 1e6) / 1e3;
  std::snprintf(buf, sizeof(buf), "%g", mm == 0 ? 0.0 : mm);
  return buf;
}

const char* RelationName(PlaceRelation r) {
  switch (r) {
    case PlaceRelation::kOn: return "on";
    case PlaceRelation::kIn: return "in";
    case PlaceRelation::kAt: return "at";
    case PlaceRelation::kNextTo: return "next to";
    case PlaceRelation::kLeftOf: return "left of";
    case PlaceRelation::kRightOf: return "right of";
    case PlaceRelation::kInFrontOf: return "front of";
    case PlaceRelation::kBehind: return "behind";
  }
  return "";
}

}  // namespace

std::string CanonicalLabel(const std::string& word) {
  std::string w;
  for (char c : word) w += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const auto b = w.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  w = w.substr(b, w.find_last_not_of(" \t\r\n") - b + 1);
  const Words words = Tokenize(w);
  size_t n = 0;
  const std::string label = MatchNoun(words, 0, false, &n);
  if (!label.empty() && n == words.size()) return label;
  if (w == "box container") return "container";
  return w;
}

std::string Instruction::task_type() const {
  if (steps.size() == 1) {
    switch (steps[0].kind) {
      case PrimitiveKind::kReach: return "reach";
      case PrimitiveKind::kPick: return "pick";
      case PrimitiveKind::kPlace: return "place";
    }
  }
  if (steps.size() == 2 && steps[0].kind == PrimitiveKind::kPick && steps[1].kind == PrimitiveKind::kPlace)
    return "pick_place";
  return "";
}

Status ParseInstruction(const std::string& text, Instruction* out) {
  if (text.size() > 512) return InvalidArgument("instruction longer than 512 characters");
  const Words tokens = Tokenize(text);
  if (tokens.empty()) return InvalidArgument("empty instruction");
  std::vector<Words> steps;
  if (Status s = SplitSteps(tokens, text, &steps); !s.ok()) return s;
  if (steps.empty()) return InvalidArgument("empty instruction");
  Instruction ins;
  ins.text = text;
  for (const Words& w : steps) {
    StepParser parser(w);
    if (Status s = parser.Parse(&ins.steps); !s.ok()) return s;
  }
  if (ins.task_type().empty())
    return InvalidArgument("'" + text + "': supported tasks are reach, pick, place, and pick then place");
  *out = std::move(ins);
  return Status::Ok();
}

std::string DescribeRef(const ObjectRef& r) {
  std::string s = r.label.empty() ? "object" : r.label;
  if (!r.colour.empty()) s += "[" + r.colour + "]";
  if (r.size != SizeWord::kNone) s += std::string("[") + SizeName(r.size) + "]";
  if (r.ordinal != 0) {
    s += "[" + (r.ordinal < 0 ? std::string("last") : std::to_string(r.ordinal)) + " from " + SideName(r.side) + "]";
  } else if (r.side != Side::kNone) {
    s += std::string("[") + SideName(r.side) + "]";
  }
  if (!r.anchor.empty()) s += std::string("[") + (r.anchor_farthest ? "farthest " : "nearest ") + DescribeRef(r.anchor[0]) + "]";
  return s;
}

std::string DescribeInstruction(const Instruction& ins) {
  std::string out;
  for (const Primitive& p : ins.steps) {
    if (!out.empty()) out += " > ";
    switch (p.kind) {
      case PrimitiveKind::kReach:
        if (p.relative) {
          std::string parts;
          const char* names[3] = {"fwd", "left", "up"};
          for (int k = 0; k < 3; ++k)
            if (p.target_m[k] != 0) parts += (parts.empty() ? "" : " ") + std::string(names[k]) + "=" + Mm(p.target_m[k]);
          out += "reach(rel " + parts + ")";
        } else {
          out += "reach(" + Mm(p.target_m[0]) + "," + Mm(p.target_m[1]) + "," + Mm(p.target_m[2]);
          if (p.tool_tilt_rad[0] != 0 || p.tool_tilt_rad[1] != 0) {
            char b[64];
            std::snprintf(b, sizeof(b), " tilt %.1f,%.1f", p.tool_tilt_rad[0] * 180.0 / 3.14159265358979323846,
                          p.tool_tilt_rad[1] * 180.0 / 3.14159265358979323846);
            out += b;
          }
          out += ")";
        }
        break;
      case PrimitiveKind::kPick: out += "pick(" + DescribeRef(p.what) + ")"; break;
      case PrimitiveKind::kPlace:
        if (p.at_target) {
          out += "place(at " + Mm(p.target_m[0]) + "," + Mm(p.target_m[1]) + "," + Mm(p.target_m[2]) + ")";
        } else if (p.destination == "table" && p.relation == PlaceRelation::kOn) {
          out += "place(on table)";
        } else {
          out += std::string("place(") + RelationName(p.relation) + " " + DescribeRef(p.where) + ")";
        }
        break;
    }
  }
  return out;
}

}  // namespace pathformer
