// The instruction parser and the grounding of what it parsed (cpp/src/tasks/instruction.cc,
// vocabulary.cc, grounding.cc): any text a user, a UI or the bus can send. Oracles: a parse gives a
// task-graph type and a description; grounding on a fixed cluttered scene returns one detection or
// a status with a message, never a pointer outside the scene.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "pathformer/tasks/grounding.h"
#include "pathformer/tasks/instruction.h"

namespace pf = pathformer;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::vector<pf::Detection> scene = {
      {"cup", {0.25, 0.10, 0.05}, {0.08, 0.08, 0.1}, 0.9, "red"},
      {"cup", {0.25, -0.10, 0.05}, {0.08, 0.08, 0.1}, 0.9, "blue"},
      {"cup", {0.26, 0.105, 0.05}, {0.08, 0.08, 0.1}, 0.9, ""},
      {"can", {0.20, 0.00, 0.06}, {0.066, 0.066, 0.12}, 0.9, "green"},
      {"can", {0.30, 0.00, 0.06}, {0.066, 0.066, 0.12}, 0.3, ""},
      {"bottle", {0.20, -0.20, 0.12}, {0.07, 0.07, 0.25}, 0.9, "gray"},
      {"container", {0.30, 0.30, 0.045}, {0.22, 0.18, 0.09}, 0.95, ""},
      {"smartphone", {0.35, -0.15, 0.005}, {0.075, 0.15, 0.01}, 0.9, "black"}};
  const std::string text(reinterpret_cast<const char*>(data), size);
  pf::Instruction ins;
  const pf::Status s = pf::ParseInstruction(text, &ins);
  if (!s.ok()) {
    if (s.message().empty()) std::abort();
    return 0;
  }
  if (ins.task_type().empty() || ins.steps.empty()) std::abort();
  if (pf::DescribeInstruction(ins).empty()) std::abort();
  pf::GroundingConfig cfg;
  for (const pf::Primitive& p : ins.steps) {
    const pf::ObjectRef* ref = p.kind == pf::PrimitiveKind::kPick ? &p.what
                               : p.kind == pf::PrimitiveKind::kPlace && !p.where.label.empty() ? &p.where
                                                                                              : nullptr;
    if (ref == nullptr) continue;
    const pf::Detection* d = nullptr;
    const pf::Status g = pf::GroundRef(*ref, scene, cfg,
                                       p.kind == pf::PrimitiveKind::kPick ? pf::GroundRole::kPick : pf::GroundRole::kDestination, &d);
    if (g.ok() ? (d < scene.data() || d >= scene.data() + scene.size()) : g.message().empty()) std::abort();
  }
  return 0;
}
