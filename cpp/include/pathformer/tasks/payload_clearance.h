// Room for the object the gripper carries. The lattice free mask keeps room for the tool
// (perception/lattice_occupancy.h: the TCP cell, one cell around it, the gripper body above), not
// for what hangs below it: a 100 mm box carried with the TCP 20 mm above a 260 mm cereal box
// sweeps through the cereal box. A TCP cell is payload-clear when no obstacle cell lies in the
// payload's box below it (its footprint, from the cell under the TCP down to its bottom) and that
// bottom stays above the table. The pick and place columns are exempt: there the object is meant
// to be low (it stands where it is picked, it is set down where it is placed).
//
// Invariants: every mask is uint8 [spec.num_cells()] in flat lattice order; a payload of 0 cells
// (nothing carried) leaves every cell clear.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"

namespace pathformer {

struct Payload {
  int below_cells = 0;             // cells below the TCP cell the object reaches (its height, cells)
  int rx_cells = 0, ry_cells = 0;  // footprint half extents in x / y, cells (centre-based rounding)
  bool present() const { return below_cells > 0; }
};

struct PayloadClearanceConfig {
  // Added to the footprint on every side: the object may sit off the TCP after the grasp (the
  // twin's slip is 30 mm; the daemon shifts the place waypoints by whole cells, not the carry).
  int margin_xy_cells = 1;
};

class PayloadClearance {
 public:
  PayloadClearance(const LatticeSpec& spec, const PayloadClearanceConfig& config) : spec_(spec), config_(config) {}

  // obstacles: 1 = something is there (the map's occupied cells, detected boxes). exempt: the (x, y)
  // columns where the payload may be low. Copies what it needs; errors on a wrong-sized mask or a
  // negative payload.
  Status Set(const std::vector<uint8_t>& obstacles, const Payload& payload,
             const std::vector<std::array<int, 2>>& exempt_columns);

  // The TCP at `tcp` can carry the payload: exempt column, no payload, or nothing in its box and
  // its bottom above the table (cell z_min is the table surface).
  bool Clear(const Cell& tcp) const;
  // Index of the first cell of `cells` that is not Clear, or -1.
  int FirstBlocked(const std::vector<Cell>& cells) const;
  // free &= Clear, cell by cell; returns how many free cells it took away.
  int Restrict(std::vector<uint8_t>* free) const;

  const Payload& payload() const { return payload_; }

 private:
  bool Exempt(int x, int y) const;

  LatticeSpec spec_;
  PayloadClearanceConfig config_;
  Payload payload_;
  std::vector<uint8_t> obstacles_;
  std::vector<std::array<int, 2>> exempt_;
};

}  // namespace pathformer
