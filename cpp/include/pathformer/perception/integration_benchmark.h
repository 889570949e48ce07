// Timing of the perception pipeline on synthetic frames, for a benchmark binary (pathformer_bench)
// or a test that prints it. Not a pass/fail check: the numbers depend on the machine.
//
// Scene: a table with three boxes inside the lattice, one of them sliding 1 cm per frame (so
// every frame clears as well as fills), seen by a 60 deg horizontal-FOV camera at
// (0.75, 0, 0.65) m looking at (0.15, 0, 0). Frames are rendered before timing starts.
#pragma once

#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"
#include "pathformer/perception/occupancy_map.h"

namespace pathformer {

struct IntegrationTiming {
  int frames = 0;
  // Wall-clock times per frame, and the calling thread's CPU time (less sensitive to a loaded
  // machine: time waiting for a core is not counted).
  double integrate_mean_ms = 0.0;      // OccupancyMap::Integrate
  double integrate_max_ms = 0.0;
  double integrate_cpu_mean_ms = 0.0;
  double lattice_mean_ms = 0.0;        // LatticeOccupancy::Update
  double lattice_cpu_mean_ms = 0.0;
  // Per frame, in order (wall ms): Integrate, and Integrate + LatticeOccupancy::Update. Frame 0
  // builds the tree from nothing (every node allocated); later frames update a tree that exists,
  // the steady state of a running camera, so both are reported apart.
  std::vector<double> integrate_ms;
  std::vector<double> total_ms;
  OccupancyMap::IntegrationStats last_stats;
};

// Integrates `num_frames` (>= 1) synthetic width x height uint16 frames into a fresh map built
// from `config`, updating a lattice (from `spec`, all-ones Omega) after each.
Status BenchmarkIntegration(int width, int height, int num_frames, const OccupancyMap::Config& config,
                            const LatticeSpec& spec, IntegrationTiming* timing);

}  // namespace pathformer
