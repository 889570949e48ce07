// Test helper: seeded cluttered decode requests on a lattice (random boxes, a start and 1-2
// waypoints 12-40 moves apart). Header-only, shared by the planning tests.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

#include "pathformer/planning/lattice_decoder.h"

namespace pathformer::testing {

// A seeded request on the shipped model's lattice: every cell free but a few random boxes, a
// start and 1-2 waypoints on free cells 12-40 moves apart (L1).
struct SeededRequest {
  std::vector<std::uint8_t> free;
  DecodeRequest request;
};

inline void MakeSeededRequest(const LatticeSpec& L, unsigned seed, SeededRequest* out) {
  std::mt19937 rng(seed);
  auto uni = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  out->free.assign(L.num_cells(), 1);
  const int boxes = uni(2, 6);
  for (int b = 0; b < boxes; ++b) {
    const Cell c0{L.x_min + uni(0, L.sx() - 6), L.y_min + uni(0, L.sy() - 6), L.z_min + uni(0, L.sz() - 6)};
    const int w = uni(2, 5), d = uni(2, 5), h = uni(2, 5);
    for (int x = 0; x < w; ++x)
      for (int y = 0; y < d; ++y)
        for (int z = 0; z < h; ++z) {
          const Cell c{c0[0] + x, c0[1] + y, c0[2] + z};
          if (L.in_bounds(c)) out->free[L.flat(c)] = 0;
        }
  }
  auto free_cell = [&]() {
    for (;;) {
      const Cell c{L.x_min + uni(2, L.sx() - 3), L.y_min + uni(2, L.sy() - 3), L.z_min + uni(2, L.sz() - 3)};
      if (out->free[L.flat(c)]) return c;
    }
  };
  DecodeRequest& r = out->request;
  r = DecodeRequest();
  r.free = &out->free;
  r.start = free_cell();
  const int n_wp = uni(1, 2);
  Cell prev = r.start;
  while (static_cast<int>(r.waypoints.size()) < n_wp) {
    const Cell c = free_cell();
    const int l1 = std::abs(c[0] - prev[0]) + std::abs(c[1] - prev[1]) + std::abs(c[2] - prev[2]);
    if (l1 < 12 || l1 > 40) continue;
    r.waypoints.push_back(c);
    prev = c;
  }
  r.phases.assign(r.waypoints.size(), PhaseId("reach"));
  if (n_wp == 2) r.phases[1] = PhaseId("descend");
  r.task = TaskId(n_wp == 2 ? "pick" : "reach");
}

}  // namespace pathformer::testing
