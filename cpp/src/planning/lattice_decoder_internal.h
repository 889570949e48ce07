// Helpers shared by the LatticeDecoder sources (lattice_decoder*.cc); not part of the API.
#pragma once

#include <chrono>

#include "pathformer/common/stopwatch.h"
#include "pathformer/lattice/lattice_spec.h"

namespace pathformer::decoder_internal {

using Clock = std::chrono::steady_clock;

using pathformer::MsSince;

// The cell one lattice move away (kMoves order); no bounds check.
inline Cell Neighbour(const Cell& c, int move) {
  return {c[0] + kMoves[move][0], c[1] + kMoves[move][1], c[2] + kMoves[move][2]};
}

}  // namespace pathformer::decoder_internal
