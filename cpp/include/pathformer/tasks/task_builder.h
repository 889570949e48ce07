// Grounds a parsed instruction on detections and builds the lattice task request the decoder
// executes: waypoints (cells) with their phases and gripper actions, in the task graph's order.
// The waypoint rules are the corpus generator's (python_train/pathformer/tasks.py); their
// constants come from the model metadata ("task_config"), not from copies in this file. One
// refinement at run time: given the map's occupied cells, place spots also keep the carried
// object's footprint clear (Build); the policy only sees a different goal cell.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"
#include "pathformer/planning/cell_filter.h"
#include "pathformer/tasks/grounding.h"
#include "pathformer/tasks/instruction.h"
#include "pathformer/tasks/payload_clearance.h"

namespace pathformer {

// Phase ids: index in the model's "phases" vocabulary.
enum Phase : int { kPhaseReach = 0, kPhaseApproach, kPhaseDescend, kPhaseLift, kPhaseTransport, kPhaseLower, kPhaseRetreat };
// Task ids: TaskId() of policy/onnx_policy.h (index in the model's "tasks" vocabulary).

struct Waypoint {
  Cell cell{{0, 0, 0}};
  int phase = kPhaseReach;
  std::string action;  // "", "grasp" or "release": happens on arrival
};

struct TaskRequest {
  std::string task_type;  // reach | pick | place | pick_place
  int task_id = 0;
  std::vector<Waypoint> waypoints;
  std::optional<std::array<double, 3>> exact_target_m;  // reach: the millimetre target itself
  std::array<double, 2> tool_tilt_rad{{0, 0}};          // reach: Primitive::tool_tilt_rad at the end
  std::string target_label;
  std::string destination;
  // The place spot chosen with an occupied mask has something under the carried object's
  // footprint (no spot reached the table / container floor): it is set down on top of that.
  bool payload_supported = false;
  // What the gripper carries from the grasp (or holds at the start) to the release: its height and
  // footprint in cells (payload_clearance.h); below_cells 0 when nothing is carried.
  Payload payload;
};

struct TaskBuilderConfig {
  int approach_up_cells = 3;  // overwritten from model metadata "task_config"
  int lift_up_cells = 5;
  int place_up_cells = 4;
  double min_confidence = 0.5;  // detections below are ignored (grounding.min_confidence follows it)
  double max_label_distance_m = 0.5;
  // Qualifiers and the speaker's directions (grounding.h).
  GroundingConfig grounding;
  // "next to", "left of" ...: the carried object's footprint ends this far from the reference
  // object's box (at least the min, so it does not touch it; at most the max, so it is beside it).
  double beside_min_gap_m = 0.01;
  double beside_max_gap_m = 0.07;
  // The anchor's box as perceived is off its true extent by the centre error (p95 5.6-7.6 mm on
  // the trials' scenes, docs/perception-accuracy.md) and the fit: the minimum gap is kept from
  // the box grown by this much on every side, so a spot beside it does not touch the real one.
  double anchor_margin_m = 0.01;
};

class TaskBuilder {
 public:
  TaskBuilder(const LatticeSpec& spec, const TaskBuilderConfig& config) : spec_(spec), config_(config) {}

  // Reads approach/lift/place_up_cells from the model's "task_config" JSON.
  static Status ConfigFromMetadata(const std::string& task_config_json, TaskBuilderConfig* config);

  // free: uint8 [num_cells] in flat lattice order (1 = free). held_label: what the gripper holds
  // (for a place-only task), "" if nothing. A relative reach ("move 20 mm up") starts from the
  // `start` cell's centre.
  //
  // occupied: uint8 [num_cells] (1 = occupied: the map's cells, before any carving), or null.
  // With it a place spot also keeps the carried object's footprint clear of obstacles (occupied
  // cells and detected boxes): on the table the nearest such column, in a container the interior
  // spot nearest its centre, so the object is set down on the table or the container floor and
  // not on the edge of (or into) another object, which the kinematically carried object would
  // shove aside or land on and tip from. When no spot is clear, the one with the lowest obstacle
  // under the footprint, released just above it (payload_supported). Without the mask: the
  // corpus rule, the TCP column only.
  // arm_allowed (or null): the arm-aware cell test (ArmLatticeMask). A table spot must be one the
  // arm can stand at, at the release cell, the cell below it (a later pick's grasp) and the hover
  // above, or the planner refuses the goal and a later pick cannot reach the object there
  // (container spots are not filtered).
  Status Build(const Instruction& instruction, const std::vector<Detection>& detections,
               const std::vector<uint8_t>& free, const Cell& start, const std::string& held_label,
               TaskRequest* out, const std::vector<uint8_t>* occupied = nullptr,
               CellFilter* arm_allowed = nullptr) const;

  int TopCellZ(double top_m) const;
  Cell CellOf(const std::array<double, 3>& p_m) const;

 private:
  Status Ground(const ObjectRef& ref, const std::vector<Detection>& detections, GroundRole role,
                const Detection** out) const;
  // A table spot (x, y) for the carried object (half extents hx, hy, m) stands `relation` of `anchor`.
  bool Beside(PlaceRelation relation, const Detection& anchor, int x, int y, double hx, double hy) const;
  bool Free(const std::vector<uint8_t>& free, const Cell& c) const;
  bool ColumnFree(const std::vector<uint8_t>& free, int x, int y, int z0, int z1) const;
  // No occupied cell in [x - rx, x + rx] x [y - ry, y + ry] x [z_lo, z_hi]; cells outside the
  // lattice count as clear (the TCP column itself is checked against the free mask).
  bool PayloadClear(const std::vector<uint8_t>& occupied, int x, int y, int rx, int ry, int z_lo, int z_hi) const;

  LatticeSpec spec_;
  TaskBuilderConfig config_;
};

// Sets to 1 every cell of `cells` (spec.num_cells() entries) whose cube overlaps the axis-aligned
// box (centre, full extents, base frame, m), from spec.z_min up: a detected object as an obstacle
// where the map may not see all of it.
void MarkBoxCells(const std::array<double, 3>& centre_m, const std::array<double, 3>& size_m, const LatticeSpec& spec,
                  std::vector<uint8_t>* cells);

}  // namespace pathformer
