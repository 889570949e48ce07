#include "bench_stats.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace pathformer::bench {

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

void Stopwatch::Restart() {
  wall0_ = std::chrono::steady_clock::now();
  cpu0_ms_ = ThreadCpuMs();
}

double Stopwatch::WallMs() const {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall0_).count();
}

double Stopwatch::CpuMs() const { return ThreadCpuMs() - cpu0_ms_; }

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double pos = std::clamp(q, 0.0, 100.0) / 100.0 * static_cast<double>(values.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  const double frac = pos - static_cast<double>(lo);
  return values[lo] + (values[hi] - values[lo]) * frac;
}

double Round(double v) {
  if (v == 0.0 || !std::isfinite(v)) return v;
  const double scale = std::pow(10.0, 3 - static_cast<int>(std::floor(std::log10(std::fabs(v)))));
  return std::round(v * scale) / scale;
}

Json Summary(const std::vector<double>& values) {
  Json j;
  j["n"] = values.size();
  if (values.empty()) return j;
  double sum = 0.0, mx = values.front();
  for (double v : values) {
    sum += v;
    mx = std::max(mx, v);
  }
  j["p50"] = Round(Percentile(values, 50.0));
  j["p99"] = Round(Percentile(values, 99.0));
  j["mean"] = Round(sum / static_cast<double>(values.size()));
  j["max"] = Round(mx);
  return j;
}

Json Rate(int numerator, int denominator) {
  if (denominator <= 0) return nullptr;
  return Round(static_cast<double>(numerator) / static_cast<double>(denominator));
}

Json Ratio(double a, double b) {
  if (!(a > 0.0) || !(b > 0.0)) return nullptr;
  return Round(a / b);
}

std::array<double, 3> LoadAverage() {
  std::array<double, 3> out{-1.0, -1.0, -1.0};
  std::FILE* f = std::fopen("/proc/loadavg", "r");
  if (f == nullptr) return out;
  if (std::fscanf(f, "%lf %lf %lf", &out[0], &out[1], &out[2]) != 3) out = {-1.0, -1.0, -1.0};
  std::fclose(f);
  return out;
}

}  // namespace pathformer::bench
