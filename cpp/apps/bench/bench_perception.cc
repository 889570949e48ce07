#include "bench_perception.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench_args.h"
#include "bench_stats.h"
#include "pathformer/collision/link_kinematics.h"
#include "pathformer/perception/rendered_frames.h"
#include "pathformer/perception/robot_self_filter.h"
#include "pathformer/perception/tabletop_perception.h"
#include "pathformer/perception/tracked_detections.h"
#include "pathformer/tasks/grounding.h"
#include "pathformer/tasks/instruction.h"
#include "pathformer/tasks/task_builder.h"

namespace pathformer::bench {
namespace {


constexpr double kPi = 3.14159265358979323846;

const char* const kPerceptionUsage =
    "usage: pathformer_bench perception --frames DIR [--repeat N] [--cpu C] [--no-color] [--stride S]\n"
    "                                   [--min-visible-px P] [--self-filter] [--verbose]\n"
    "  DIR: written by `python -m pathformer.sim.render_frames --out DIR`.\n"
    "  Each frame is processed --repeat times in a row (default 5) as one static sequence: the\n"
    "  per-frame scores are of the first pass, the tracked scores of the tracker after the last,\n"
    "  the times of every pass (tracking included). Truth objects with fewer than P visible depth\n"
    "  pixels (default 150) count neither as found nor as missed. Frames of one sequence\n"
    "  (python -m pathformer.trials.frames) go through one tracker in order, --repeat times; a\n"
    "  sequence with an instruction is then grounded as the daemon grounds it (the reported\n"
    "  tracks with the planner's confidence floor) and checked against its target's truth.\n"
    "  --self-filter: drop the arm's points at each frame's recorded joint state (frames of\n"
    "  python -m pathformer.trials.frames --camera-sees-robot; the default URDF).\n";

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
  std::vector<double> size_err_mm[3];  // signed: seen - truth (footprint long, short; height)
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
    const char* dims[3] = {"long", "short", "height"};
    for (int k = 0; k < 3; ++k) {
      j["size_error_mm"][dims[k]] = {{"p05", Percentile(size_err_mm[k], 5)}, {"p50", Percentile(size_err_mm[k], 50)},
                                     {"p95", Percentile(size_err_mm[k], 95)}};
    }
    return j;
  }
};

struct Est {
  Eigen::Vector3d centre, size;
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
    const double tl = std::max(o.size_m.x(), o.size_m.y()), ts = std::min(o.size_m.x(), o.size_m.y());
    s->size_err_mm[0].push_back(1000.0 * (e.size.x() - tl));
    s->size_err_mm[1].push_back(1000.0 * (e.size.y() - ts));
    s->size_err_mm[2].push_back(1000.0 * (e.size.z() - o.size_m.z()));
    if ((o.shape == "box" || o.shape == "container") && e.shape != ObjectShape::kCylinder) {
      s->yaw_deg.push_back(YawError(o, e.yaw) * 180.0 / kPi);
    }
  }
  for (size_t e = 0; e < est.size(); ++e) s->spurious += !used[e];
}

// What grounding makes of a trial's instruction on the reported tracks, as the daemon's planner
// does it (same confidence floor): "ok", or why not ("wrong_object", "not_found", "ambiguous",
// "colour", "parse"), for the pick and then the destination / anchor.
struct GroundOutcome {
  std::string pick = "ok", place = "ok";
  std::string detail;
};

bool SameObject(const Detection& d, const TruthObject& t) {
  return std::hypot(d.position_m[0] - t.centre_m.x(), d.position_m[1] - t.centre_m.y()) < 0.06;
}

std::string Why(const Status& s) {
  const std::string& m = s.message();
  if (m.rfind("ambiguous", 0) == 0) return "ambiguous";
  if (m.rfind("cannot tell colour", 0) == 0) return "colour";
  if (m.rfind("not found", 0) == 0) return "not_found";
  return "other";
}

GroundOutcome GroundTrial(const RenderedFrame& f, const std::vector<DetectionBox>& boxes) {
  GroundOutcome g;
  Instruction ins;
  if (!ParseInstruction(f.instruction, &ins).ok()) {
    g.pick = "parse";
    return g;
  }
  std::vector<Detection> dets;
  for (const DetectionBox& b : boxes) {
    Detection d;
    d.label = b.label;
    for (int k = 0; k < 3; ++k) {
      d.position_m[k] = b.position_m[k];
      d.size_m[k] = b.size_m[k];
    }
    d.confidence = b.confidence;
    d.colour = b.color;
    dets.push_back(d);
  }
  GroundingConfig cfg = TaskBuilderConfig().grounding;
  cfg.min_confidence = TaskBuilderConfig().min_confidence;
  for (const Primitive& p : ins.steps) {
    const Detection* d = nullptr;
    if (p.kind == PrimitiveKind::kPick) {
      const Status s = GroundRef(p.what, dets, cfg, GroundRole::kPick, &d);
      if (!s.ok()) {
        g.pick = Why(s);
        g.detail = s.message();
      } else if (f.target >= 0 && !SameObject(*d, f.objects[f.target])) {
        g.pick = "wrong_object";
        g.detail = "picked " + d->label + " at (" + std::to_string(d->position_m[0]) + ", " +
                   std::to_string(d->position_m[1]) + ")";
      }
    } else if (p.kind == PrimitiveKind::kPlace && !p.at_target &&
               !(p.destination == "table" && (p.relation == PlaceRelation::kOn || p.relation == PlaceRelation::kIn))) {
      ObjectRef ref = p.where;
      if (ref.label.empty()) ref.label = p.destination;
      const Status s = GroundRef(ref, dets, cfg, p.destination == "table" ? GroundRole::kAnchor : GroundRole::kDestination, &d);
      if (!s.ok()) {
        g.place = Why(s);
        if (g.detail.empty()) g.detail = s.message();
      } else if (f.destination >= 0 && !SameObject(*d, f.objects[f.destination])) {
        g.place = "wrong_object";
      }
    }
  }
  return g;
}

int Usage(const std::string& err) {
  std::fprintf(stderr, "pathformer_bench perception: error: %s\n%s", err.c_str(), kPerceptionUsage);
  return 2;
}

}  // namespace

int RunPerceptionBench(int argc, char** argv) {
  std::string dir;
  int repeat = 5, cpu = -1, stride = 1, min_visible = 150;
  bool color = true, verbose = false, self_filter = false;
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
    } else if (a == "--self-filter") {
      self_filter = true;
    } else if (a == "--verbose") {
      verbose = true;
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
  LinkKinematics kin;
  if (self_filter) {
    if (Status s = LinkKinematics::FromUrdfFile(PATHFORMER_DEFAULT_URDF, &kin); !s.ok()) return Usage(s.ToString());
  }
  RobotSelfFilter robot(kin);
  int robot_points = 0;
  TabletopPerception::Config cfg;
  cfg.stride = stride;
  std::map<std::string, Scores> per_frame, tracked, groundable;
  std::map<std::string, std::vector<double>> times, cpu_times;
  std::map<std::string, std::vector<double>> stage_ms[5];
  int errors = 0;
  std::map<std::string, std::map<std::string, int>> grounding;  // level -> outcome -> trials
  for (size_t first = 0; first < frames.size();) {
    // One sequence: consecutive frames with the same non-empty name, else one frame.
    size_t last = first + 1;
    while (!frames[first].sequence.empty() && last < frames.size() && frames[last].sequence == frames[first].sequence) {
      ++last;
    }
    TabletopPerception perception(cfg, cat);
    PerceptionFrame out;
    std::int64_t utime = 0;
    for (int r = 0; r < repeat; ++r) {
      for (size_t fi = first; fi < last; ++fi) {
        const RenderedFrame& f = frames[fi];
        const std::string key = f.level + " " + std::to_string(f.width) + "x" + std::to_string(f.height);
        // Wall time and this thread's CPU time: on a loaded host the wall time includes waiting for
        // the core; the CPU time is what a frame costs.
        timespec c0, c1;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
        const auto t0 = std::chrono::steady_clock::now();
        RgbdView view = f.View(utime, color);
        if (self_filter && f.q.size() == 6) {
          Vector6d q;
          for (int k = 0; k < 6; ++k) q[k] = f.q[k];
          if (robot.SetJoints(q).ok()) view.self_filter = &robot;
        }
        const Status s = perception.Process(view, &out);
        robot_points += out.num_robot_points;
        utime += 100000;
        times[key].push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
        cpu_times[key].push_back(1e3 * (c1.tv_sec - c0.tv_sec) + 1e-6 * (c1.tv_nsec - c0.tv_nsec));
        if (!s.ok()) {
          ++errors;
          continue;
        }
        const double st[5] = {out.timings.points_ms, out.timings.plane_ms, out.timings.segment_ms, out.timings.fit_ms,
                              out.timings.track_ms};
        for (int k = 0; k < 5; ++k) stage_ms[k][key].push_back(st[k]);
        if (r == 0 && verbose && fi == first) {  // per object, to stderr: what a failed score was made of
          std::fprintf(stderr, "frame %s seed %d %s\n", f.file.c_str(), f.seed, f.sequence.c_str());
          for (const TruthObject& o : f.objects) {
            std::fprintf(stderr, "truth %-10s %-6s (%6.3f %6.3f %5.3f) size (%5.3f %5.3f %5.3f) px %d\n", o.label.c_str(),
                         o.color.c_str(), o.centre_m.x(), o.centre_m.y(), o.centre_m.z(), o.size_m.x(), o.size_m.y(),
                         o.size_m.z(), o.visible_px);
          }
          for (const FrameObject& o : out.objects) {
            const auto& g = o.geometry;
            std::fprintf(stderr, "  seen %-10s %-9s (%6.3f %6.3f %5.3f) size (%5.3f %5.3f %5.3f) conf %.2f colour %s corners %.2f hull %.2f low %.2f open %x\n",
                         o.label.class_index >= 0 ? cat.classes[o.label.class_index].label.c_str() : "unknown",
                         ObjectShapeName(g.shape), g.centre_base_m.x(), g.centre_base_m.y(), g.centre_base_m.z(),
                         g.size_m.x(), g.size_m.y(), g.size_m.z(), o.label.confidence,
                         o.label.color.index >= 0 ? cat.colors[o.label.color.index].name.c_str() : "-", g.corner_fill,
                         g.hull_fill, g.low_inside_fraction, static_cast<unsigned>(g.open_sides));
          }
        }
        if (r == 0) {
          std::vector<Est> est;
          for (const FrameObject& o : out.objects) {
            est.push_back({o.geometry.centre_base_m, o.geometry.size_m, o.geometry.yaw_rad, o.geometry.shape, o.label.class_index,
                           o.label.color.index});
          }
          Score(f, est, cat, min_visible, &per_frame[f.level]);
        }
      }
    }
    // After the sequence: what the tracker reports, and what the planner may use of it.
    const RenderedFrame& f = frames[last - 1];
    const double floor = TaskBuilderConfig().min_confidence;
    std::vector<Est> est, usable;
    for (const Track& t : perception.tracks()) {
      if (!t.reported()) continue;
      const Est e{t.geometry.centre_base_m, t.geometry.size_m, t.geometry.yaw_rad, t.geometry.shape, t.class_index, t.color_index};
      est.push_back(e);
      if (t.confidence >= floor) usable.push_back(e);
    }
    Score(f, est, cat, min_visible, &tracked[f.level]);
    Score(f, usable, cat, min_visible, &groundable[f.level]);
    if (!f.instruction.empty()) {
      std::vector<DetectionBox> boxes;
      ReportedBoxes(perception.tracks(), cat, &boxes);
      const GroundOutcome g = GroundTrial(f, boxes);
      auto& m = grounding[f.level];
      m["trials"] += 1;
      m["ok"] += g.pick == "ok" && g.place == "ok";
      if (g.pick != "ok") m["pick_" + g.pick] += 1;
      if (g.place != "ok") m["place_" + g.place] += 1;
      if (verbose && (g.pick != "ok" || g.place != "ok")) {
        std::fprintf(stderr, "GROUNDING %s '%s': pick %s, place %s: %s\n", f.sequence.c_str(), f.instruction.c_str(),
                     g.pick.c_str(), g.place.c_str(), g.detail.c_str());
        for (const DetectionBox& b : boxes) {
          std::fprintf(stderr, "   track %-10s %-6s (%6.3f %6.3f %5.3f) conf %.2f %s\n", b.label.c_str(), b.color.c_str(),
                       b.position_m.x(), b.position_m.y(), b.position_m.z(), b.confidence, TrackStateName(b.state));
        }
      }
    }
    first = last;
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
  j["self_filter"] = self_filter;
  j["robot_points_dropped"] = robot_points;
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) == 3) j["loadavg"] = {load[0], load[1], load[2]};
  for (auto& [level, s] : per_frame) j["per_frame"][level] = s.ToJson();
  for (auto& [level, s] : tracked) j["tracked"][level] = s.ToJson();
  // Tracks the planner uses (confidence >= its floor); a reported track below it is seen but
  // cannot be named in an instruction.
  j["groundable_confidence"] = TaskBuilderConfig().min_confidence;
  for (auto& [level, s] : groundable) j["groundable"][level] = s.ToJson();
  for (auto& [level, m] : grounding) j["grounding"][level] = m;
  const char* stage_names[5] = {"points", "plane", "segment", "fit_classify", "track"};
  for (auto& [key, v] : times) {
    Json t;
    t["n"] = v.size();
    t["p50_ms"] = Percentile(v, 50);
    t["p95_ms"] = Percentile(v, 95);
    t["max_ms"] = *std::max_element(v.begin(), v.end());
    t["cpu_p50_ms"] = Percentile(cpu_times[key], 50);
    t["cpu_p95_ms"] = Percentile(cpu_times[key], 95);
    for (int k = 0; k < 5; ++k) t["stage_p50_ms"][stage_names[k]] = Percentile(stage_ms[k][key], 50);
    j["time_per_frame"][key] = t;
  }
  std::printf("%s\n", j.dump(1).c_str());
  return 0;
}

}  // namespace pathformer::bench
