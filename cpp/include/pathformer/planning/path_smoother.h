// Any-angle smoothing of a lattice path: runs of cells replaced by straight segments between
// cell centres ("string pulling"). A lattice path moves along the six axis directions only, so a
// diagonal displacement costs its L1 length, up to sqrt(3) x the straight line.
//
// A straight segment is accepted only when every cell it touches is usable: its supercover (every
// cell whose closed cube, side one resolution around the centre, meets the segment, the cells it
// only grazes at an edge or corner included) is inside the lattice, free in the TCP mask and
// allowed by the optional CellFilter (the arm-aware mask). The TCP on the segment therefore never
// stands in a cell the lattice path could not have entered. Corners are always cells of the input
// path, so the output keeps its first and last cell and every index the caller fixes (the task
// waypoints: a leg never crosses one).
//
// Methods: kGreedy jumps from each corner to the farthest later cell it sees (few segment tests
// in open space); kShortest is the shortest corner chain through the visibility graph of the
// leg's cells (all pairs tested, at most as long as kGreedy's).
//
// Not thread-safe (workspace); the workspace grows to the longest leg once and is reused.
#pragma once

#include <cstdint>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"
#include "pathformer/planning/cell_filter.h"

namespace pathformer {

class PathSmoother {
 public:
  struct Config {
    enum class Method { kGreedy, kShortest };
    Method method = Method::kGreedy;
    // Longest straight segment considered, in path steps (0: a whole leg). Bounds the cost of a
    // leg that winds through clutter, where few long segments are clear.
    int max_span_steps = 0;
  };

  PathSmoother(const LatticeSpec& lattice, const Config& config);

  // Corner indices into path for the whole path: ascending, first 0, last path.size() - 1, every
  // index of `fixed` among them. Between two consecutive corners a, b either b == a + 1 (the
  // path's own step, kept as it is) or SegmentClear(path[a], path[b]). path: in-lattice cells.
  // Errors: InvalidArgument for a wrong-sized mask, a cell outside the lattice or a fixed index
  // outside the path.
  Status Smooth(const std::vector<uint8_t>& free, CellFilter* allowed, const std::vector<Cell>& path,
                const std::vector<int>& fixed, std::vector<int>* corners);

  // One leg: appends the corners in (lo, hi] to *corners (hi always last). Same invariant.
  Status SmoothLeg(const std::vector<uint8_t>& free, CellFilter* allowed, const std::vector<Cell>& path, int lo,
                   int hi, std::vector<int>* corners);

  // True when every supercover cell of the segment between the centres of a and b is in the
  // lattice, free and allowed. The free mask is tested along the whole segment before the filter
  // is asked (the filter may be costly: the arm mask decides a cell by IK and collision checks).
  bool SegmentClear(const std::vector<uint8_t>& free, CellFilter* allowed, const Cell& a, const Cell& b) const;

  // The supercover of the segment between the centres of a and b, in traversal order from a (a
  // and b included, no duplicates). Exact: integer arithmetic on the boundary crossings.
  static void SupercoverCells(const Cell& a, const Cell& b, std::vector<Cell>* out);

  const Config& config() const { return config_; }

 private:
  Status CheckPath(const std::vector<uint8_t>& free, const std::vector<Cell>& path) const;

  LatticeSpec lattice_;
  Config config_;
  // kShortest workspace, per leg index: length of the best chain to it and its predecessor.
  std::vector<double> dist_;
  std::vector<int> prev_;
  std::vector<int> chain_;
};

}  // namespace pathformer
