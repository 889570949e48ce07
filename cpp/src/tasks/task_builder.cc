#include "pathformer/tasks/task_builder.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "pathformer/policy/onnx_policy.h"

namespace pathformer {

Status TaskBuilder::ConfigFromMetadata(const std::string& json_text, TaskBuilderConfig* config) {
  auto j = nlohmann::json::parse(json_text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return InvalidArgument("task_config metadata is not a JSON object");
  auto get = [&](const char* k, int* v) -> bool {
    auto it = j.find(k);
    if (it == j.end() || !it->is_number_integer() || it->get<int>() < 1 || it->get<int>() > 20) return false;
    *v = it->get<int>();
    return true;
  };
  if (!get("approach_up_cells", &config->approach_up_cells) || !get("lift_up_cells", &config->lift_up_cells) ||
      !get("place_up_cells", &config->place_up_cells))
    return InvalidArgument("task_config metadata lacks approach_up_cells/lift_up_cells/place_up_cells");
  return Status::Ok();
}

// Same rounding as Python's round() (half to even) so cells agree with the corpus generator.
Cell TaskBuilder::CellOf(const std::array<double, 3>& p_m) const {
  Cell c;
  for (int k = 0; k < 3; ++k) c[k] = static_cast<int>(std::nearbyint(p_m[k] / spec_.resolution_m));
  return c;
}

// Highest cell whose [20z-10, 20z+10] mm interval overlaps (0, top): pathformer.scenes.top_cell_z.
int TaskBuilder::TopCellZ(double top_m) const {
  const double res = spec_.resolution_m;
  return static_cast<int>(std::ceil((top_m - res / 2) / res - 1e-9));
}

bool TaskBuilder::Free(const std::vector<uint8_t>& free, const Cell& c) const {
  return spec_.in_bounds(c) && free[spec_.flat(c)] != 0;
}

bool TaskBuilder::ColumnFree(const std::vector<uint8_t>& free, int x, int y, int z0, int z1) const {
  for (int z = std::min(z0, z1); z <= std::max(z0, z1); ++z)
    if (!Free(free, {x, y, z})) return false;
  return true;
}

Status TaskBuilder::Ground(const std::string& label, const std::vector<Detection>& detections,
                           bool graspable_only, const Detection** out) const {
  std::vector<const Detection*> cand;
  std::string seen;
  for (const Detection& d : detections) {
    if (!(d.confidence >= config_.min_confidence)) continue;
    if (graspable_only && d.label == "container") continue;
    if (!seen.empty()) seen += ", ";
    seen += d.label;
    if (label.empty() || CanonicalLabel(d.label) == label) cand.push_back(&d);
  }
  const std::string what = label.empty() ? std::string("an object") : "'" + label + "'";
  if (cand.empty())
    return NotFound("no " + what + " among the detections" + (seen.empty() ? std::string(" (none)") : " (" + seen + ")"));
  if (cand.size() > 1)
    return InvalidArgument("ambiguous: " + what + " matches " + std::to_string(cand.size()) +
                           " detections (" + seen + "); name the object");
  *out = cand[0];
  return Status::Ok();
}

Status TaskBuilder::Build(const Instruction& ins, const std::vector<Detection>& detections,
                          const std::vector<uint8_t>& free, const Cell& start, const std::string& held_label,
                          TaskRequest* out) const {
  if (static_cast<int>(free.size()) != spec_.num_cells()) return InvalidArgument("free mask has the wrong size");
  if (!Free(free, start)) return OutOfRange("the current TCP cell is not a free workspace cell");
  TaskRequest req;
  req.task_type = ins.task_type();
  req.task_id = TaskId(req.task_type);
  if (req.task_id < 0) return InvalidArgument("unsupported task '" + ins.text + "'");
  int held_cells = 1;
  if (!held_label.empty()) {
    for (const Detection& d : detections)
      if (CanonicalLabel(d.label) == CanonicalLabel(held_label))
        held_cells = TopCellZ(d.size_m[2]) + 1;
  }
  Cell last = start;
  for (const Primitive& p : ins.steps) {
    if (p.kind == PrimitiveKind::kReach) {
      for (double v : p.target_m)
        if (!std::isfinite(v)) return InvalidArgument("reach target is not finite");
      const Cell c = CellOf(p.target_m);
      if (!spec_.in_bounds(c)) return OutOfRange("reach target is outside the lattice");
      if (!Free(free, c)) return OutOfRange("reach target is outside the workspace or blocked");
      req.waypoints.push_back({c, kPhaseReach, ""});
      req.exact_target_m = p.target_m;
      last = c;
    } else if (p.kind == PrimitiveKind::kPick) {
      const Detection* d = nullptr;
      Status s = Ground(p.object, detections, /*graspable_only=*/true, &d);
      if (!s.ok()) return s;
      const Cell g0 = CellOf(d->position_m);
      const int gz = TopCellZ(d->position_m[2] + d->size_m[2] / 2) + 1;
      if (!ColumnFree(free, g0[0], g0[1], gz, gz + config_.lift_up_cells))
        return NoSolution("the approach above the " + d->label + " is blocked or out of reach");
      req.waypoints.push_back({{g0[0], g0[1], gz + config_.approach_up_cells}, kPhaseApproach, ""});
      req.waypoints.push_back({{g0[0], g0[1], gz}, kPhaseDescend, "grasp"});
      req.waypoints.push_back({{g0[0], g0[1], gz + config_.lift_up_cells}, kPhaseLift, ""});
      req.target_label = d->label;
      held_cells = TopCellZ(d->size_m[2]) + 1;
      last = req.waypoints.back().cell;
    } else {
      int px = 0, py = 0, pz = 1 + held_cells, hover = 0;
      if (p.at_target) {
        const Cell c = CellOf(p.target_m);
        px = c[0];
        py = c[1];
        pz = std::max(c[2], 1);
        hover = pz + config_.place_up_cells;
      } else if (p.destination == "table") {
        // The free table spot nearest to where the TCP is, ties by flat index (deterministic).
        long best = std::numeric_limits<long>::max();
        for (int x = spec_.x_min; x <= spec_.x_max; ++x)
          for (int y = spec_.y_min; y <= spec_.y_max; ++y) {
            if (!ColumnFree(free, x, y, pz, pz + config_.place_up_cells)) continue;
            if (!req.target_label.empty() && req.waypoints.size() >= 2 && x == req.waypoints[1].cell[0] &&
                y == req.waypoints[1].cell[1])
              continue;  // not back where it was picked
            const long d2 = long(x - last[0]) * (x - last[0]) + long(y - last[1]) * (y - last[1]);
            if (d2 < best) {
              best = d2;
              px = x;
              py = y;
            }
          }
        if (best == std::numeric_limits<long>::max()) return NoSolution("no free table spot to place on");
        hover = pz + config_.place_up_cells;
      } else {
        const Detection* d = nullptr;
        Status s = Ground(p.destination, detections, /*graspable_only=*/false, &d);
        if (!s.ok()) return s;
        const Cell c = CellOf(d->position_m);
        px = c[0];
        py = c[1];
        const int top = TopCellZ(d->position_m[2] + d->size_m[2] / 2);
        if (d->label == "container") {
          hover = std::max(pz + config_.place_up_cells, top + 3);
        } else {  // on top of another object
          pz = top + 1 + held_cells;
          hover = pz + config_.place_up_cells;
        }
        req.destination = d->label;
      }
      if (!ColumnFree(free, px, py, pz, hover)) return NoSolution("the place location is blocked or out of reach");
      req.waypoints.push_back({{px, py, hover}, kPhaseTransport, ""});
      req.waypoints.push_back({{px, py, pz}, kPhaseLower, "release"});
      req.waypoints.push_back({{px, py, hover}, kPhaseRetreat, ""});
      if (req.destination.empty()) req.destination = p.at_target ? "target" : p.destination;
      last = req.waypoints.back().cell;
    }
  }
  if (!req.waypoints.empty() && req.waypoints.front().cell == start && req.waypoints.size() == 1)
    return InvalidArgument("the TCP is already at the target");
  *out = std::move(req);
  return Status::Ok();
}

}  // namespace pathformer
