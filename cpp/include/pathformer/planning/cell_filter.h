// A legality test on lattice cells beyond a free mask, asked lazily, cell by cell, as a decoder
// or A* meets them (the runtime's arm-aware mask, ArmLatticeMask): a plan touches a few hundred
// cells, so only those are ever tested. The model's input stays the free mask; the filter only
// removes moves. Implementations may cache their verdicts; they must be deterministic for an
// unchanged map.
#pragma once

namespace pathformer {

class CellFilter {
 public:
  virtual ~CellFilter() = default;
  // flat: LatticeSpec::flat index of a cell inside the lattice. False: never move there.
  virtual bool Allowed(int flat) = 0;
};

}  // namespace pathformer
