#include "pathformer/perception/integration_benchmark.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>
#include <vector>

#include "pathformer/perception/lattice_occupancy.h"
#include "pathformer/perception/synthetic_depth.h"

namespace pathformer {
namespace {

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

}  // namespace

Status BenchmarkIntegration(int width, int height, int num_frames,
                            const OccupancyMap::Config& config, const LatticeSpec& spec,
                            IntegrationTiming* timing) {
  if (timing == nullptr) return InvalidArgument("BenchmarkIntegration: null output");
  if (num_frames < 1) return InvalidArgument("BenchmarkIntegration: num_frames must be >= 1");
  std::unique_ptr<OccupancyMap> map;
  if (Status s = OccupancyMap::Create(config, &map); !s.ok()) return s;
  std::unique_ptr<LatticeOccupancy> lattice;
  if (Status s = LatticeOccupancy::Create(spec, LatticeOccupancy::Config{}, &lattice); !s.ok()) {
    return s;
  }
  const PinholeIntrinsics k = MakeIntrinsics(width, height, 60.0 * M_PI / 180.0);
  const Eigen::Isometry3d T_base_camera =
      LookAt(Eigen::Vector3d(0.75, 0.0, 0.65), Eigen::Vector3d(0.15, 0.0, 0.0));

  std::vector<std::vector<std::uint8_t>> buffers(static_cast<std::size_t>(num_frames));
  std::vector<DepthFrame> frames(static_cast<std::size_t>(num_frames));
  for (int i = 0; i < num_frames; ++i) {
    SyntheticScene scene;
    scene.boxes.push_back({{0.25, -0.25, 0.0}, {0.35, -0.15, 0.12}});
    scene.boxes.push_back({{-0.05, 0.10, 0.0}, {0.05, 0.30, 0.25}});
    const double dy = 0.01 * (i % 20);  // the slider goes back and forth over 20 cm
    scene.boxes.push_back({{0.10, -0.10 + dy, 0.0}, {0.18, -0.02 + dy, 0.08}});
    if (Status s = RenderDepth(scene, k, T_base_camera, DepthEncoding::kUint16Millimetres,
                               &buffers[i], &frames[i]);
        !s.ok()) {
      return s;
    }
  }

  using Clock = std::chrono::steady_clock;
  double integrate_sum = 0.0, integrate_max = 0.0, lattice_sum = 0.0;
  double integrate_cpu_sum = 0.0, lattice_cpu_sum = 0.0;
  timing->integrate_ms.clear();
  timing->total_ms.clear();
  for (const DepthFrame& frame : frames) {
    const double c0 = ThreadCpuMs();
    const auto t0 = Clock::now();
    if (Status s = map->Integrate(frame); !s.ok()) return s;
    const auto t1 = Clock::now();
    const double c1 = ThreadCpuMs();
    if (Status s = lattice->Update(*map); !s.ok()) return s;
    const auto t2 = Clock::now();
    const double c2 = ThreadCpuMs();
    integrate_cpu_sum += c1 - c0;
    lattice_cpu_sum += c2 - c1;
    const double integrate_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    integrate_sum += integrate_ms;
    integrate_max = std::max(integrate_max, integrate_ms);
    const double lattice_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
    lattice_sum += lattice_ms;
    timing->integrate_ms.push_back(integrate_ms);
    timing->total_ms.push_back(integrate_ms + lattice_ms);
  }
  timing->frames = num_frames;
  timing->integrate_mean_ms = integrate_sum / num_frames;
  timing->integrate_max_ms = integrate_max;
  timing->lattice_mean_ms = lattice_sum / num_frames;
  timing->integrate_cpu_mean_ms = integrate_cpu_sum / num_frames;
  timing->lattice_cpu_mean_ms = lattice_cpu_sum / num_frames;
  timing->last_stats = map->last_stats();
  return Status::Ok();
}

}  // namespace pathformer
