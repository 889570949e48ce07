// The lattice ("where" grid) as the Python side defines it (pathformer.lattice.LatticeSpec).
// Its one definition is python_train/pathformer/lattice.json, compiled into lattice_default.h
// (DefaultLatticeSpec(): the lattice this runtime is built for); a model or corpus carries its own
// copy in its metadata / manifest, which is parsed here and checked against it. Cell (x, y, z) is the TCP at resolution_m * (x, y, z) in the base frame;
// arrays are indexed [x - x_min, y - y_min, z - z_min], flat = (i * sy + j) * sz + k.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "pathformer/lattice/lattice_default.h"

namespace pathformer {

using Cell = std::array<int, 3>;

// The 6-connected move vocabulary, in the model's output order (TERMINAL = 6 is "stop").
inline constexpr int kNumMoves = lattice_default::kNumMoves;
inline constexpr int kTerminal = kNumMoves;
inline constexpr std::array<std::array<int, 3>, kNumMoves> kMoves = lattice_default::kMoves;

struct LatticeSpec {
  double resolution_m = 0.0;
  int x_min = 0, x_max = -1, y_min = 0, y_max = -1, z_min = 0, z_max = -1;

  int sx() const { return x_max - x_min + 1; }
  int sy() const { return y_max - y_min + 1; }
  int sz() const { return z_max - z_min + 1; }
  int num_cells() const { return sx() * sy() * sz(); }
  bool in_bounds(const Cell& c) const {
    return c[0] >= x_min && c[0] <= x_max && c[1] >= y_min && c[1] <= y_max && c[2] >= z_min &&
           c[2] <= z_max;
  }
  int flat(const Cell& c) const {
    return ((c[0] - x_min) * sy() + (c[1] - y_min)) * sz() + (c[2] - z_min);
  }
  Cell unflat(int f) const {
    const int k = f % sz();
    const int j = (f / sz()) % sy();
    const int i = f / (sz() * sy());
    return {i + x_min, j + y_min, k + z_min};
  }
  bool operator==(const LatticeSpec& o) const {
    return resolution_m == o.resolution_m && x_min == o.x_min && x_max == o.x_max &&
           y_min == o.y_min && y_max == o.y_max && z_min == o.z_min && z_max == o.z_max;
  }
};

// The lattice the runtime is built for (lattice.json): a model trained on another one is refused.
inline LatticeSpec DefaultLatticeSpec() {
  LatticeSpec s;
  s.resolution_m = lattice_default::kResolutionM;
  s.x_min = lattice_default::kXMin;
  s.x_max = lattice_default::kXMax;
  s.y_min = lattice_default::kYMin;
  s.y_max = lattice_default::kYMax;
  s.z_min = lattice_default::kZMin;
  s.z_max = lattice_default::kZMax;
  return s;
}

// Parses the JSON object written by LatticeSpec.to_json(). Returns false and sets *error on
// malformed input (missing keys, empty ranges, non-positive resolution, another move vocabulary).
bool ParseLatticeSpec(const std::string& json_text, LatticeSpec* spec, std::string* error);

// "(x, y, z)": a cell as error messages name it.
std::string CellText(const Cell& c);

}  // namespace pathformer
