#include "bench_perception.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench_args.h"
#include "bench_stats.h"
#include "pathformer/perception/rendered_frames.h"
#include "pathformer/perception/tabletop_perception.h"

namespace pathformer::bench {
namespace {


constexpr double kPi = 3.14159265358979323846;

const char* const kPerceptionUsage =
    "usage: pathformer_bench perception --frames DIR [--repeat N] [--cpu C] [--no-color] [--stride S]\n"
    "                                   [--min-visible-px P]\n"
    "  DIR: written by `python -m pathformer.sim.render_frames --out DIR`.\n"
    "  Each frame is processed --repeat times in a row (default 5) as one static sequence: the\n"
    "  per-frame scores are of the first pass, the tracked scores of the tracker after the last,\n"
    "  the times of every pass (tracking included). Truth objects with fewer than P visible depth\n"
    "  pixels (default 150) count neither as found nor as missed.\n";

// Yaw error of a box under its symmetry: a turn by pi (by pi/2 for a near-square footprint).
double YawError(const TruthObject& t, double yaw_est) {
  double yaw = t.yaw_rad;
  const double sx = t.size_m.x(), sy = t.size_m.y();
  if (sy > sx) yaw += kPi / 2;  // the estimate's x is the long side
  const double period = std::abs(sx - sy) < 0.1 * std::max(sx, sy) ? kPi / 2 : kPi;
  double d = std::fmod(std::abs(yaw_est - yaw), period);
  return std::min(d, period - d);
}

struct Scores {
  int truth = 0, matched = 0, label_ok = 0, color_ok = 0, color_n = 0, missed = 0, spurious = 0, frames = 0;
  std::vector<double> centre_mm, yaw_deg;
  Json ToJson() const {
    Json j;
    j["frames"] = frames;
    j["truth_objects"] = truth;
    j["matched"] = matched;
    j["label_accuracy"] = matched ? static_cast<double>(label_ok) / matched : 0.0;
    j["color_accuracy"] = color_n ? static_cast<double>(color_ok) / color_n : 0.0;
    j["missed"] = missed;
    j["missed_rate"] = truth ? static_cast<double>(missed) / truth : 0.0;
    j["spurious"] = spurious;
    j["spurious_per_frame"] = frames ? static_cast<double>(spurious) / frames : 0.0;
    j["centre_error_mm"] = {{"p50", Percentile(centre_mm, 50)}, {"p95", Percentile(centre_mm, 95)}};
    j["yaw_error_deg_boxes"] = {{"p50", Percentile(yaw_deg, 50)}, {"p95", Percentile(yaw_deg, 95)},
                                {"n", yaw_deg.size()}};
    return j;
  }
};

struct Est {
  Eigen::Vector3d centre;
  double yaw;
  ObjectShape shape;
  int class_index, color_index;
};

// Greedy nearest matching within 6 cm (footprint centres).
void Score(const RenderedFrame& f, const std::vector<Est>& est, const ObjectCatalogue& cat, int min_visible,
           Scores* s) {
  s->frames += 1;
  std::vector<int> used(est.size(), 0);
  struct P {
    double d;
    int t, e;
  };
  std::vector<P> pairs;
  for (size_t t = 0; t < f.objects.size(); ++t) {
    for (size_t e = 0; e < est.size(); ++e) {
      const double d = (f.objects[t].centre_m.head<2>() - est[e].centre.head<2>()).norm();
      if (d < 0.06) pairs.push_back({d, static_cast<int>(t), static_cast<int>(e)});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const P& a, const P& b) { return a.d < b.d; });
  std::vector<int> tmatch(f.objects.size(), -1);
  for (const P& p : pairs) {
    if (tmatch[p.t] >= 0 || used[p.e]) continue;
    tmatch[p.t] = p.e;
    used[p.e] = 1;
  }
  for (size_t t = 0; t < f.objects.size(); ++t) {
    const TruthObject& o = f.objects[t];
    const bool counted = o.visible_px >= min_visible;
    if (tmatch[t] < 0) {
      if (counted) {
        s->truth += 1;
        s->missed += 1;
      }
      continue;
    }
    if (!counted) continue;  // found although barely visible: neither a hit nor spurious
    s->truth += 1;
    s->matched += 1;
    const Est& e = est[tmatch[t]];
    s->label_ok += e.class_index >= 0 && cat.classes[e.class_index].label == o.label;
    if (e.color_index >= 0) {
      s->color_n += 1;
      s->color_ok += cat.colors[e.color_index].name == o.color;
    }
    s->centre_mm.push_back(1000.0 * (e.centre - o.centre_m).norm());
    if ((o.shape == "box" || o.shape == "container") && e.shape != ObjectShape::kCylinder) {
      s->yaw_deg.push_back(YawError(o, e.yaw) * 180.0 / kPi);
    }
  }
  for (size_t e = 0; e < est.size(); ++e) s->spurious += !used[e];
}

int Usage(const std::string& err) {
  std::fprintf(stderr, "pathformer_bench perception: error: %s\n%s", err.c_str(), kPerceptionUsage);
  return 2;
}

}  // namespace

int RunPerceptionBench(int argc, char** argv) {
  std::string dir;
  int repeat = 5, cpu = -1, stride = 1, min_visible = 150;
  bool color = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](const char* name) -> const char* { return i + 1 < argc ? argv[++i] : (Usage(std::string(name) + " needs a value"), nullptr); };
    if (a == "-h" || a == "--help") {
      std::fputs(kPerceptionUsage, stdout);
      return 0;
    } else if (a == "--frames") {
      const char* v = next("--frames");
      if (!v) return 2;
      dir = v;
    } else if (a == "--repeat" || a == "--cpu" || a == "--stride" || a == "--min-visible-px") {
      const char* v = next(a.c_str());
      if (!v) return 2;
      char* end = nullptr;
      const long n = std::strtol(v, &end, 10);
      if (*end != '\0' || n < (a == "--cpu" ? 0 : 1) || n > 100000) return Usage("bad value for " + a + ": " + v);
      (a == "--repeat" ? repeat : a == "--cpu" ? cpu : a == "--stride" ? stride : min_visible) = static_cast<int>(n);
    } else if (a == "--no-color") {
      color = false;
    } else {
      return Usage("unknown flag " + a);
    }
  }
  if (dir.empty()) return Usage("--frames DIR is required");
  int pinned = -1;
  if (Status s = PinToOneCore(cpu, &pinned); !s.ok()) return Usage(s.ToString());
  std::vector<RenderedFrame> frames;
  if (Status s = LoadRenderedFrames(dir, &frames); !s.ok() || frames.empty()) {
    std::fprintf(stderr, "pathformer_bench perception: %s\n", s.ok() ? "no frames" : s.ToString().c_str());
    return 1;
  }
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  TabletopPerception::Config cfg;
  cfg.stride = stride;
  std::map<std::string, Scores> per_frame, tracked;
  std::map<std::string, std::vector<double>> times;
  std::map<std::string, std::vector<double>> stage_ms[5];
  int errors = 0;
  for (const RenderedFrame& f : frames) {
    TabletopPerception perception(cfg, cat);
    PerceptionFrame out;
    const std::string key = f.level + " " + std::to_string(f.width) + "x" + std::to_string(f.height);
    for (int r = 0; r < repeat; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      const Status s = perception.Process(f.View(static_cast<std::int64_t>(r) * 100000, color), &out);
      times[key].push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      if (!s.ok()) {
        ++errors;
        continue;
      }
      const double st[5] = {out.timings.points_ms, out.timings.plane_ms, out.timings.segment_ms, out.timings.fit_ms,
                            out.timings.track_ms};
      for (int k = 0; k < 5; ++k) stage_ms[k][key].push_back(st[k]);
      if (r == 0) {
        std::vector<Est> est;
        for (const FrameObject& o : out.objects) {
          est.push_back({o.geometry.centre_base_m, o.geometry.yaw_rad, o.geometry.shape, o.label.class_index,
                         o.label.color.index});
        }
        Score(f, est, cat, min_visible, &per_frame[f.level]);
      }
    }
    std::vector<Est> est;
    for (const Track& t : perception.tracks()) {
      if (t.reported()) {
        est.push_back({t.geometry.centre_base_m, t.geometry.yaw_rad, t.geometry.shape, t.class_index, t.color_index});
      }
    }
    Score(f, est, cat, min_visible, &tracked[f.level]);
  }
  Json j;
  j["frames_dir"] = dir;
  j["frames"] = frames.size();
  j["repeat"] = repeat;
  j["cpu"] = pinned;
  j["stride"] = stride;
  j["color"] = color;
  j["min_visible_px"] = min_visible;
  j["errors"] = errors;
  for (auto& [level, s] : per_frame) j["per_frame"][level] = s.ToJson();
  for (auto& [level, s] : tracked) j["tracked"][level] = s.ToJson();
  const char* stage_names[5] = {"points", "plane", "segment", "fit_classify", "track"};
  for (auto& [key, v] : times) {
    Json t;
    t["n"] = v.size();
    t["p50_ms"] = Percentile(v, 50);
    t["p95_ms"] = Percentile(v, 95);
    t["max_ms"] = *std::max_element(v.begin(), v.end());
    for (int k = 0; k < 5; ++k) t["stage_p50_ms"][stage_names[k]] = Percentile(stage_ms[k][key], 50);
    j["time_per_frame"][key] = t;
  }
  std::printf("%s\n", j.dump(1).c_str());
  return 0;
}

}  // namespace pathformer::bench
