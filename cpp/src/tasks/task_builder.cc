#include "pathformer/tasks/task_builder.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <nlohmann/json.hpp>

#include "pathformer/policy/onnx_policy.h"

namespace pathformer {
namespace {

// The object a place step goes into / onto (a hand-built Primitive may only name its label).
ObjectRef DestinationRef(const Primitive& p) {
  if (!p.where.label.empty()) return p.where;
  ObjectRef r;
  r.label = p.destination;
  return r;
}

std::string RelationPhrase(PlaceRelation r) {
  switch (r) {
    case PlaceRelation::kNextTo: return "next to";
    case PlaceRelation::kLeftOf: return "left of";
    case PlaceRelation::kRightOf: return "right of";
    case PlaceRelation::kInFrontOf: return "in front of";
    case PlaceRelation::kBehind: return "behind";
    case PlaceRelation::kIn: return "in";
    case PlaceRelation::kOn: return "on";
    case PlaceRelation::kAt: return "at";
  }
  return "";
}

}  // namespace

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

bool TaskBuilder::PayloadClear(const std::vector<uint8_t>& occupied, int x, int y, int rx, int ry, int z_lo,
                               int z_hi) const {
  for (int i = x - rx; i <= x + rx; ++i)
    for (int j = y - ry; j <= y + ry; ++j)
      for (int k = std::max(z_lo, spec_.z_min); k <= z_hi; ++k) {
        const Cell c{i, j, k};
        if (spec_.in_bounds(c) && occupied[spec_.flat(c)] != 0) return false;
      }
  return true;
}

bool TaskBuilder::ColumnFree(const std::vector<uint8_t>& free, int x, int y, int z0, int z1) const {
  for (int z = std::min(z0, z1); z <= std::max(z0, z1); ++z)
    if (!Free(free, {x, y, z})) return false;
  return true;
}

Status TaskBuilder::Ground(const ObjectRef& ref, const std::vector<Detection>& detections, GroundRole role,
                           const Detection** out) const {
  GroundingConfig g = config_.grounding;
  g.min_confidence = config_.min_confidence;
  return GroundRef(ref, detections, g, role, out);
}

bool TaskBuilder::Beside(PlaceRelation relation, const Detection& a, int x, int y, double hx, double hy) const {
  const double sx = x * spec_.resolution_m, sy = y * spec_.resolution_m;
  const double ax = a.size_m[0] / 2, ay = a.size_m[1] / 2;
  const double vx = sx - a.position_m[0], vy = sy - a.position_m[1];
  if (relation == PlaceRelation::kNextTo) {
    // Box-to-box gap: the larger of the per-axis gaps (0 when the boxes overlap on both axes).
    const double gx = std::fabs(vx) - (ax + hx), gy = std::fabs(vy) - (ay + hy);
    const double gap = std::max(gx, gy);
    return gap >= config_.beside_min_gap_m + config_.anchor_margin_m && gap <= config_.beside_max_gap_m;
  }
  const Side side = relation == PlaceRelation::kLeftOf    ? Side::kLeft
                    : relation == PlaceRelation::kRightOf ? Side::kRight
                    : relation == PlaceRelation::kInFrontOf ? Side::kFront
                                                          : Side::kBack;
  const std::array<double, 2> d = DirectionXY(side, config_.grounding);
  const std::array<double, 2> q{{-d[1], d[0]}};  // across
  const double along = vx * d[0] + vy * d[1], across = vx * q[0] + vy * q[1];
  // Extents of both boxes along / across the direction.
  const double a_along = std::fabs(d[0]) * ax + std::fabs(d[1]) * ay, a_across = std::fabs(q[0]) * ax + std::fabs(q[1]) * ay;
  const double p_along = std::fabs(d[0]) * hx + std::fabs(d[1]) * hy;
  const double gap = along - a_along - p_along;
  return gap >= config_.beside_min_gap_m + config_.anchor_margin_m && gap <= config_.beside_max_gap_m &&
         std::fabs(across) <= a_across + spec_.resolution_m;
}

Status TaskBuilder::Build(const Instruction& ins, const std::vector<Detection>& detections,
                          const std::vector<uint8_t>& free, const Cell& start, const std::string& held_label,
                          TaskRequest* out, const std::vector<uint8_t>* occupied, CellFilter* arm_allowed) const {
  if (static_cast<int>(free.size()) != spec_.num_cells()) return InvalidArgument("free mask has the wrong size");
  if (occupied != nullptr && static_cast<int>(occupied->size()) != spec_.num_cells())
    return InvalidArgument("occupied mask has the wrong size");
  if (!Free(free, start)) return OutOfRange("the current TCP cell is not a free workspace cell");
  TaskRequest req;
  req.task_type = ins.task_type();
  req.task_id = TaskId(req.task_type);
  if (req.task_id < 0) return InvalidArgument("unsupported task '" + ins.text + "'");
  int held_cells = 1;
  // The carried object's footprint half extents, cells (centre-based rounding of its bounding box).
  int held_rx = 0, held_ry = 0;
  auto footprint = [&](const Detection& d) {
    held_rx = static_cast<int>(std::lround(d.size_m[0] / 2 / spec_.resolution_m));
    held_ry = static_cast<int>(std::lround(d.size_m[1] / 2 / spec_.resolution_m));
  };
  if (!held_label.empty()) {
    for (const Detection& d : detections)
      if (CanonicalLabel(d.label) == CanonicalLabel(held_label)) {
        held_cells = TopCellZ(d.size_m[2]) + 1;
        footprint(d);
      }
  }
  // What a payload must not land on: the map's occupied cells plus the cells of every detected
  // object's box (objects thinner than the map's table margin, a phone, never reach the map),
  // except containers (their open inside is the map's business) and the object being carried.
  // Built once, at the first place step (the carried object is known by then).
  std::vector<uint8_t> obstacles;
  auto mark_obstacles = [&](const std::string& carried) {
    if (occupied == nullptr || !obstacles.empty()) return;
    obstacles = *occupied;
    for (const Detection& d : detections) {
      if (!(d.confidence >= config_.min_confidence) || d.label == "container") continue;
      if (!carried.empty() && CanonicalLabel(d.label) == CanonicalLabel(carried)) continue;
      MarkBoxCells(d.position_m, d.size_m, spec_, &obstacles);
    }
  };
  // Highest obstacle cell under the payload at (x, y) in [z_lo, z_hi], spec_.z_min - 1 if none (or
  // without an occupied mask): the payload is lowered to just above it.
  auto support_top = [&](int x, int y, int z_lo, int z_hi) {
    if (occupied == nullptr) return spec_.z_min - 1;
    for (int z = z_hi; z >= z_lo; --z)
      if (!PayloadClear(obstacles, x, y, held_rx, held_ry, z, z)) return z;
    return spec_.z_min - 1;
  };
  Cell last = start;
  for (const Primitive& p : ins.steps) {
    if (p.kind == PrimitiveKind::kReach) {
      for (double v : p.target_m)
        if (!std::isfinite(v)) return InvalidArgument("reach target is not finite");
      std::array<double, 3> target_m = p.target_m;
      if (p.relative) {  // (forward, left, up) in the speaker's frame, from the start cell
        const auto f = DirectionXY(Side::kBack, config_.grounding), l = DirectionXY(Side::kLeft, config_.grounding);
        const double r = spec_.resolution_m;
        target_m = {last[0] * r + p.target_m[0] * f[0] + p.target_m[1] * l[0],
                    last[1] * r + p.target_m[0] * f[1] + p.target_m[1] * l[1], last[2] * r + p.target_m[2]};
      }
      const Cell c = CellOf(target_m);
      if (!spec_.in_bounds(c)) return OutOfRange("reach target is outside the lattice");
      if (!Free(free, c)) return OutOfRange("reach target is outside the workspace or blocked");
      req.waypoints.push_back({c, kPhaseReach, ""});
      req.exact_target_m = target_m;
      req.tool_tilt_rad = p.tool_tilt_rad;
      last = c;
    } else if (p.kind == PrimitiveKind::kPick) {
      const Detection* d = nullptr;
      ObjectRef what = p.what;
      if (what.label.empty() && !p.object.empty()) what.label = p.object;  // a hand-built Primitive
      Status s = Ground(what, detections, GroundRole::kPick, &d);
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
      footprint(*d);
      last = req.waypoints.back().cell;
    } else {
      int px = 0, py = 0, pz = 1 + held_cells, hover = 0;
      if (p.at_target) {
        const Cell c = CellOf(p.target_m);
        px = c[0];
        py = c[1];
        pz = std::max(c[2], 1);
        hover = pz + config_.place_up_cells;
      } else if (const Detection* dest = nullptr;
                 p.destination == "table" ||
                 (Ground(DestinationRef(p), detections, GroundRole::kDestination, &dest).ok() &&
                  CanonicalLabel(dest->label) == "container")) {
        // "next to the bottle", "left of the kettle": a table spot beside the reference object.
        const Detection* anchor = nullptr;
        if (p.destination == "table" && p.relation != PlaceRelation::kOn && p.relation != PlaceRelation::kIn) {
          Status s = Ground(p.where, detections, GroundRole::kAnchor, &anchor);
          if (!s.ok()) return s;
        }
        // Candidates: every table column, or the container's interior columns. Each is ranked by
        // (support under the payload, pick margin (below), squared distance to the reference
        // column, flat index): a spot where the object reaches the table / floor first, that a
        // later pick can still reach, nearest to where the TCP is (table) or to the container's
        // centre; ties by flat index (deterministic).
        int x0 = spec_.x_min, x1 = spec_.x_max, y0 = spec_.y_min, y1 = spec_.y_max;
        Cell ref = anchor != nullptr ? CellOf(anchor->position_m) : last;
        const double payload_hx = (held_rx + 0.5) * spec_.resolution_m, payload_hy = (held_ry + 0.5) * spec_.resolution_m;
        bool any_floor_spot = false;  // a container column with nothing under the footprint
        int container_top = 0;
        const bool container = dest != nullptr;
        if (container) {
          const Detection* d = dest;
          ref = CellOf(d->position_m);
          container_top = TopCellZ(d->position_m[2] + d->size_m[2] / 2);
          if (occupied == nullptr) {
            x0 = x1 = ref[0];   // the corpus rule: the container's centre column
            y0 = y1 = ref[1];
          } else {
            x0 = std::max(x0, static_cast<int>(std::lround((d->position_m[0] - d->size_m[0] / 2) / spec_.resolution_m)));
            x1 = std::min(x1, static_cast<int>(std::lround((d->position_m[0] + d->size_m[0] / 2) / spec_.resolution_m)));
            y0 = std::max(y0, static_cast<int>(std::lround((d->position_m[1] - d->size_m[1] / 2) / spec_.resolution_m)));
            y1 = std::min(y1, static_cast<int>(std::lround((d->position_m[1] + d->size_m[1] / 2) / spec_.resolution_m)));
          }
          req.destination = d->label;
        }
        mark_obstacles(req.target_label.empty() ? held_label : req.target_label);
        const int base_pz = 1 + held_cells;
        auto hover_of = [&](int z) {
          return container ? std::max(z + config_.place_up_cells, container_top + 3) : z + config_.place_up_cells;
        };
        long best_d2 = std::numeric_limits<long>::max();
        int best_support = std::numeric_limits<int>::max();
        bool best_margin = false;
        for (int x = x0; x <= x1; ++x)
          for (int y = y0; y <= y1; ++y) {
            if (!container && !req.target_label.empty() && req.waypoints.size() >= 2 &&
                x == req.waypoints[1].cell[0] && y == req.waypoints[1].cell[1])
              continue;  // not back where it was picked
            if (anchor != nullptr && !Beside(p.relation, *anchor, x, y, payload_hx, payload_hy)) continue;
            // A container's floor (10 mm) and its depth noise fill the first cell above the
            // table, where a payload at base_pz has its bottom anyway: not a support.
            const int support = support_top(x, y, spec_.z_min + (container ? 2 : 0), hover_of(base_pz) - 1);
            // Beside another object means on the table: a spot whose footprint holds any other
            // object (the map's cells or a detected box) is not one.
            if (anchor != nullptr && occupied != nullptr && support >= spec_.z_min) continue;
            if (container && support < spec_.z_min) any_floor_spot = true;
            const int z = std::max(base_pz, support + 1 + held_cells);
            // From z - 1, the cell a later pick grasps the set-down object from: a spot the arm
            // can place on but not pick from again (e.g. far out, where Omega thins) is refused.
            const int top = hover_of(z);
            if (!ColumnFree(free, x, y, z - 1, top)) continue;
            // The release cell z is where the place segment's plan ends (its goal posture), z - 1
            // where a later pick grasps the object again, the hover above both: all three.
            if (!container && arm_allowed != nullptr &&
                !(arm_allowed->Allowed(spec_.flat({x, y, z})) && arm_allowed->Allowed(spec_.flat({x, y, z - 1})) &&
                  arm_allowed->Allowed(spec_.flat({x, y, top}))))
              continue;  // the arm would stand in an obstacle there, now or when it picks it again
            // Margin (runtime rule only): the object comes to rest up to a cell off this column
            // (grasp offset) and a later pick grounds it on a noisy detection, so it may look one
            // column over; prefer spots whose 4 neighbour columns can be picked from too (beside
            // an obstacle or Omega's edge, e.g. the unreachable hole around the base).
            bool margin = occupied != nullptr;
            for (const auto& [dx, dy] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}})
              margin = margin && ColumnFree(free, x + dx, y + dy, z - 1, top);
            const long d2 = long(x - ref[0]) * (x - ref[0]) + long(y - ref[1]) * (y - ref[1]);
            if (support < best_support ||
                (support == best_support && (margin > best_margin || (margin == best_margin && d2 < best_d2)))) {
              best_support = support;
              best_margin = margin;
              best_d2 = d2;
              px = x;
              py = y;
              pz = z;
            }
          }
        if (best_d2 == std::numeric_limits<long>::max()) {
          if (anchor != nullptr)
            return NoSolution("cannot place: no free table spot " + RelationPhrase(p.relation) + " the " +
                              CanonicalLabel(anchor->label) + " within reach");
          if (!container) return NoSolution("cannot place: no free table spot to place on");
          if (occupied != nullptr && !any_floor_spot) return NoSolution("cannot place: container full");
          return NoSolution("cannot place: the container is blocked above or out of reach");
        }
        req.payload_supported = best_support >= spec_.z_min;
        if (anchor != nullptr) req.destination = RelationPhrase(p.relation) + " " + CanonicalLabel(anchor->label);
        hover = hover_of(pz);
      } else {
        const Detection* d = nullptr;
        Status s = Ground(DestinationRef(p), detections, GroundRole::kDestination, &d);
        if (!s.ok()) return s;
        const Cell c = CellOf(d->position_m);
        px = c[0];
        py = c[1];
        const int top = TopCellZ(d->position_m[2] + d->size_m[2] / 2);
        pz = top + 1 + held_cells;  // on top of another object
        hover = pz + config_.place_up_cells;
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
  if (!req.target_label.empty() || !held_label.empty()) req.payload = Payload{held_cells, held_rx, held_ry};
  if (!req.waypoints.empty() && req.waypoints.front().cell == start && req.waypoints.size() == 1)
    return InvalidArgument("the TCP is already at the target");
  *out = std::move(req);
  return Status::Ok();
}

void MarkBoxCells(const std::array<double, 3>& centre_m, const std::array<double, 3>& size_m, const LatticeSpec& spec,
                  std::vector<uint8_t>* cells) {
  const double r = spec.resolution_m;
  int lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {  // cells whose cube overlaps the box
    lo[k] = static_cast<int>(std::floor((centre_m[k] - size_m[k] / 2) / r + 0.5));
    hi[k] = static_cast<int>(std::ceil((centre_m[k] + size_m[k] / 2) / r - 0.5));
  }
  for (int x = lo[0]; x <= hi[0]; ++x)
    for (int y = lo[1]; y <= hi[1]; ++y)
      for (int z = std::max(lo[2], spec.z_min); z <= hi[2]; ++z)
        if (spec.in_bounds({x, y, z})) (*cells)[spec.flat({x, y, z})] = 1;
}

}  // namespace pathformer
