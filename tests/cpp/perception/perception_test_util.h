// Shared fixtures of the perception tests: the default lattice, the standard camera, the truth
// rasterization of a box (pathformer.scenes.object_cells for boxes), the Python Omega.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/lattice/lattice_spec.h"
#include "pathformer/perception/synthetic_depth.h"

namespace pathformer::test {

inline LatticeSpec DefaultSpec() {
  LatticeSpec s;
  s.resolution_m = 0.02;
  s.x_min = -22; s.x_max = 22;
  s.y_min = -22; s.y_max = 22;
  s.z_min = 0; s.z_max = 34;
  return s;
}

inline Eigen::Isometry3d StandardCamera() {
  return LookAt(Eigen::Vector3d(0.75, 0.0, 0.65), Eigen::Vector3d(0.15, 0.0, 0.0));
}

// Cells whose cube (edge res, centred on the cell) overlaps the open box, in flat order.
inline std::vector<std::uint8_t> BoxCells(const LatticeSpec& spec, const SyntheticBox& b) {
  std::vector<std::uint8_t> occ(spec.num_cells(), 0);
  const double h = 0.5 * spec.resolution_m;
  for (int f = 0; f < spec.num_cells(); ++f) {
    const Cell c = spec.unflat(f);
    bool in = true;
    for (int a = 0; a < 3; ++a) {
      const double centre = c[a] * spec.resolution_m;
      in = in && centre + h > b.min_base_m[a] && centre - h < b.max_base_m[a];
    }
    occ[f] = in ? 1 : 0;
  }
  return occ;
}

// Omega from the Python side (raw uint8, flat order), or empty when the venv is not available.
inline std::vector<std::uint8_t> LoadPythonOmega(const std::string& tmp_path) {
  const std::string python = PATHFORMER_PYTHON;
  if (python.empty()) return {};
  const std::string cmd = "cd '" + std::string(PATHFORMER_SOURCE_DIR) + "/python_train' && '" +
                          python + "' -m pathformer.workspace --dump-omega '" + tmp_path +
                          "' > /dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0) return {};
  std::ifstream in(tmp_path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

}  // namespace pathformer::test
