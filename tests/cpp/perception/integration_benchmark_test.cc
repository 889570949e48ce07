// Prints the integration time of the perception pipeline (not a timed test: nothing here fails
// because a machine is slow). Target: <= 15 ms per 640x480 frame with clearing.
#include "pathformer/perception/integration_benchmark.h"

#include <cstdio>

#include <gtest/gtest.h>

#include "perception_test_util.h"

namespace pathformer {
namespace {

void Report(int w, int h, int stride, double resolution_m, int frames) {
  OccupancyMap::Config config;
  config.stride = stride;
  config.resolution_m = resolution_m;
  IntegrationTiming t;
  const Status s = BenchmarkIntegration(w, h, frames, config, test::DefaultSpec(), &t);
  ASSERT_TRUE(s.ok()) << s.ToString();
  std::printf("[perception timing] %4dx%-4d stride %d res %.3f m: integrate %.2f ms/frame "
              "(cpu %.2f, max wall %.2f), lattice %.2f ms (cpu %.2f); hits %d rays %d "
              "free voxels %d hit voxels %d\n",
              w, h, stride, resolution_m, t.integrate_mean_ms, t.integrate_cpu_mean_ms,
              t.integrate_max_ms, t.lattice_mean_ms, t.lattice_cpu_mean_ms,
              t.last_stats.num_hits, t.last_stats.num_rays,
              t.last_stats.num_free_updates, t.last_stats.num_hit_updates);
  EXPECT_GT(t.last_stats.num_hit_updates, 0);
  EXPECT_GT(t.last_stats.num_free_updates, 0);
}

TEST(IntegrationBenchmarkTest, PrintsPerFrameTimes) {
  Report(640, 480, 1, 0.02, 20);
  Report(640, 480, 2, 0.02, 20);
  Report(1280, 720, 1, 0.02, 10);
  Report(1280, 720, 2, 0.02, 10);
  Report(640, 480, 1, 0.01, 10);
}

TEST(IntegrationBenchmarkTest, RejectsBadArguments) {
  IntegrationTiming t;
  EXPECT_FALSE(BenchmarkIntegration(640, 480, 0, {}, test::DefaultSpec(), &t).ok());
  EXPECT_FALSE(BenchmarkIntegration(0, 480, 1, {}, test::DefaultSpec(), &t).ok());
  EXPECT_FALSE(BenchmarkIntegration(64, 48, 1, {}, test::DefaultSpec(), nullptr).ok());
}

}  // namespace
}  // namespace pathformer
