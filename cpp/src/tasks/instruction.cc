#include "pathformer/tasks/instruction.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace pathformer {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::vector<std::string> Words(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string w;
  while (in >> w) out.push_back(w);
  return out;
}

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

bool ParseNumber(const std::string& w, double* v) {
  if (w.empty()) return false;
  char* end = nullptr;
  const double d = std::strtod(w.c_str(), &end);
  if (end == w.c_str() || *end != '\0' || !std::isfinite(d)) return false;
  *v = d;
  return true;
}

// "X Y Z" millimetres starting at words[i].
bool ParseTargetMm(const std::vector<std::string>& w, size_t i, std::array<double, 3>* target_m) {
  if (w.size() != i + 3) return false;
  for (int k = 0; k < 3; ++k) {
    double v;
    if (!ParseNumber(w[i + k], &v) || std::fabs(v) > 10000.0) return false;
    (*target_m)[k] = v / 1000.0;
  }
  return true;
}

// Object phrase: drops articles; "object"/"thing"/"item" mean "any graspable object" ("").
std::string ObjectPhrase(const std::vector<std::string>& w, size_t from) {
  std::string label;
  for (size_t i = from; i < w.size(); ++i) {
    const std::string& x = w[i];
    if (x == "the" || x == "a" || x == "an" || x == "up") continue;
    if (!label.empty()) label += " ";
    label += x;
  }
  if (label == "object" || label == "thing" || label == "item") return "";
  return label.empty() ? std::string("\x01") : CanonicalLabel(label);
}

}  // namespace

std::string CanonicalLabel(const std::string& word) {
  const std::string w = Lower(Trim(word));
  if (w == "phone" || w == "cellphone" || w == "mobile" || w == "smart phone") return "smartphone";
  if (w == "bin" || w == "box container" || w == "tray" || w == "basket") return "container";
  if (w == "mug") return "cup";
  if (w == "block") return "cube";
  if (w == "tin" || w == "soda can") return "can";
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
  Instruction ins;
  ins.text = text;
  if (text.size() > 512) return InvalidArgument("instruction longer than 512 characters");
  const std::string lower = Lower(text);
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t p = lower.find('>', start);
    parts.push_back(Trim(lower.substr(start, p == std::string::npos ? std::string::npos : p - start)));
    if (p == std::string::npos) break;
    start = p + 1;
  }
  for (const std::string& part : parts) {
    const std::vector<std::string> w = Words(part);
    if (w.empty()) return InvalidArgument("empty step in instruction '" + text + "'");
    Primitive prim;
    const std::string& verb = w[0];
    if (verb == "reach" || verb == "goto" || verb == "move") {
      size_t i = (w.size() > 1 && w[1] == "to") ? 2 : 1;
      if (!ParseTargetMm(w, i, &prim.target_m))
        return InvalidArgument("'" + part + "': expected 'reach X Y Z' in millimetres");
      prim.kind = PrimitiveKind::kReach;
    } else if (verb == "pickup" || verb == "pick" || verb == "grasp" || verb == "grab") {
      prim.kind = PrimitiveKind::kPick;
      prim.object = ObjectPhrase(w, 1);
      if (prim.object == "\x01") return InvalidArgument("'" + part + "': which object should be picked?");
    } else if (verb == "place" || verb == "put" || verb == "drop") {
      prim.kind = PrimitiveKind::kPlace;
      size_t i = 1;
      if (i < w.size() && (w[i] == "it" || w[i] == "object")) ++i;
      if (i >= w.size()) return InvalidArgument("'" + part + "': place where? ('in container', 'on table', 'at X Y Z')");
      const std::string prep = w[i];
      if (prep == "at") {
        if (!ParseTargetMm(w, i + 1, &prim.target_m))
          return InvalidArgument("'" + part + "': expected 'place at X Y Z' in millimetres");
        prim.at_target = true;
        prim.destination = "target";
      } else if (prep == "in" || prep == "into" || prep == "on" || prep == "onto") {
        std::string dest = ObjectPhrase(w, i + 1);
        if (dest == "\x01" || dest.empty()) return InvalidArgument("'" + part + "': place in/on what?");
        prim.destination = dest;
      } else {
        return InvalidArgument("'" + part + "': place where? ('in container', 'on table', 'at X Y Z')");
      }
    } else {
      return InvalidArgument("'" + part + "': unknown action '" + verb + "' (reach, pickup, place)");
    }
    ins.steps.push_back(prim);
  }
  if (ins.task_type().empty())
    return InvalidArgument("'" + text + "': supported tasks are reach, pickup, place, pickup > place");
  *out = std::move(ins);
  return Status::Ok();
}

}  // namespace pathformer
