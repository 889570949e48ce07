// Wall time for the timing breakdowns that plans and decodes report (steady clock: never jumps).
#pragma once

#include <chrono>

namespace pathformer {

// Milliseconds from t0 to now.
inline double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace pathformer
