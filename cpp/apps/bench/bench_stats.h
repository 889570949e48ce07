// Small measurement helpers of pathformer_bench: wall and thread-CPU stopwatches, percentiles
// (numpy's linear interpolation, so numbers match a Python re-analysis) and their JSON summaries.
#pragma once

#include <array>
#include <chrono>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace pathformer::bench {

using Json = nlohmann::ordered_json;

// Thread CPU time (ms): unlike wall time it does not count time spent waiting for the core, so
// it is the steadier number on a loaded machine.
double ThreadCpuMs();

// Wall (steady clock) and thread-CPU time since construction or Restart().
class Stopwatch {
 public:
  Stopwatch() { Restart(); }
  void Restart();
  double WallMs() const;
  double CpuMs() const;

 private:
  std::chrono::steady_clock::time_point wall0_;
  double cpu0_ms_ = 0.0;
};

// q-th percentile (q in [0, 100]) with linear interpolation between order statistics
// (numpy.percentile's default). Empty input: 0.
double Percentile(std::vector<double> values, double q);

// v to 4 significant digits, for a readable report (far below the run-to-run noise).
double Round(double v);

// {"n", "p50", "p99", "mean", "max"} in the unit of the samples; {"n": 0} when empty.
Json Summary(const std::vector<double>& values);

// Fraction in [0, 1], or null when the denominator is 0.
Json Rate(int numerator, int denominator);
// a / b, or null when either is not positive (a ratio of medians of empty sets says nothing).
Json Ratio(double a, double b);

// The 1, 5 and 15 minute load averages from /proc/loadavg ({-1, -1, -1} if unreadable).
std::array<double, 3> LoadAverage();

}  // namespace pathformer::bench
