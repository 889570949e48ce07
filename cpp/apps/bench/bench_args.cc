#include "bench_args.h"

#include <sched.h>

#include <algorithm>
#include <cstdlib>
#include <iterator>
#include <map>

#ifndef PATHFORMER_PYTHON
#define PATHFORMER_PYTHON ""
#endif

namespace pathformer::bench {

const char* const kUsage =
    "usage: pathformer_bench [--corpus DIR | --n N] [--seed S] [--model PATH] [--requests N]\n"
    "                        [--quick] [--python PATH] [--frames N] [--ompl-time-limit S] [--cpu K]\n"
    "                        [--beam B] [--beam-prune X] [--draft N]\n"
    "                        [--no-broad-phase] [--no-arm-mask] [--ompl-simplify S] [--plan-log FILE]\n"
    "  --corpus DIR          an existing corpus (`pathformer corpus` output) instead of generating one\n"
    "  --n N                 trajectories to generate with the Python corpus generator (default 300;\n"
    "                        --quick: 60)\n"
    "  --seed S              corpus generator seed (default 97)\n"
    "  --model PATH          ONNX policy (default: the embedded model)\n"
    "  --ort-compare-model PATH  another graph of the same model (e.g. int8, pathformer.quantize)\n"
    "                        timed per call beside the ONNX Runtime options (decode.ort_options)\n"
    "  --requests N          requests benchmarked: the corpus's first N whose start and waypoint IK\n"
    "                        solutions are collision free (default 100; --quick: 5)\n"
    "  --quick               a tiny workload (smoke test): 5 requests, 2 frames, 3 KV-cache repetitions\n"
    "  --python PATH         Python of the project venv (default: the build's PATHFORMER_PYTHON)\n"
    "  --frames N            depth frames per resolution (default 30; --quick: 2)\n"
    "  --ompl-time-limit S   RRTConnect time limit per segment query, seconds (default 1)\n"
    "  --ompl-simplify S     OMPL path simplifier budget per segment, seconds (default 1; 0 = off)\n"
    "  --plan-log FILE       one JSON line per request: our plan's parts, repairs and attempts, OMPL's times\n"
    "  --beam B              width of the beam decode variants, in [1, 64] (default 5; the JSON keys\n"
    "                        stay decode.beam5*, decode.beam_width is B; the full plan's retry keeps 5)\n"
    "  --beam-prune X        threshold of the pruned beam variants, nats (default 4)\n"
    "  --draft N             moves drafted per speculative call (greedy, beam and the full plan;\n"
    "                        default: the runtime's LatticeDecoder::Config::speculative_draft)\n"
    "  --cpu K               the core to pin to (default: the first core this process may use)\n"
    "  --no-broad-phase      FCL alone against the octree (CollisionChecker::Config::octree_broad_phase\n"
    "                        off), for our planner and the OMPL peer alike\n"
    "  --no-arm-mask         the runtime's planners without the arm-aware lattice mask (ArmLatticeMask);\n"
    "                        full_plan.without_arm_mask times that planner beside them either way\n"
    "Prints one JSON object on stdout.\n";

namespace {

bool ParseInt(const std::string& s, long lo, long hi, int* out) {
  if (s.empty() || s.size() > 10) return false;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (end == nullptr || *end != '\0' || v < lo || v > hi) return false;
  *out = static_cast<int>(v);
  return true;
}

bool ParseDouble(const std::string& s, double lo, double hi, double* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == nullptr || *end != '\0' || !(v >= lo && v <= hi)) return false;
  *out = v;
  return true;
}

}  // namespace

std::string ParseArgs(int argc, char** argv, Args* a) {
  a->python = PATHFORMER_PYTHON;
  std::map<std::string, std::string> kv;
  static const char* kValued[] = {"--corpus", "--n",      "--seed",   "--model",           "--requests",
                                  "--python", "--frames", "--cpu",    "--ompl-time-limit", "--beam-prune",
                                  "--draft",  "--beam",   "--ompl-simplify",   "--plan-log",
                                  "--ort-compare-model"};
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "-h" || flag == "--help") return "help";
    if (flag == "--no-broad-phase") {
      if (!a->broad_phase) return "--no-broad-phase given twice";
      a->broad_phase = false;
      continue;
    }
    if (flag == "--no-arm-mask") {
      if (!a->arm_mask) return "--no-arm-mask given twice";
      a->arm_mask = false;
      continue;
    }
    if (flag == "--quick") {
      if (a->quick) return "--quick given twice";
      a->quick = true;
      continue;
    }
    if (std::find(std::begin(kValued), std::end(kValued), flag) == std::end(kValued)) {
      return "unknown argument '" + flag + "'";
    }
    if (i + 1 >= argc) return flag + " needs a value";
    if (kv.count(flag)) return flag + " given twice";
    kv[flag] = argv[++i];
  }
  if (a->quick) {
    a->n = 60;  // seed 97 has 5 arm-feasible requests among its first 45 (3 among 30)
    a->requests = 5;
    a->frames = 2;
    a->kv_reps = 3;
  }
  if (kv.count("--corpus") && kv.count("--n")) return "--corpus and --n are exclusive";
  if (kv.count("--corpus")) {
    a->corpus = kv["--corpus"];
    if (a->corpus.empty()) return "--corpus must not be empty";
  }
  if (kv.count("--n") && !ParseInt(kv["--n"], 1, 1000000, &a->n)) {
    return "--n must be an integer in [1, 1000000], got '" + kv["--n"] + "'";
  }
  if (kv.count("--seed") && !ParseInt(kv["--seed"], 0, 2147483647, &a->seed)) {
    return "--seed must be a non-negative integer, got '" + kv["--seed"] + "'";
  }
  if (kv.count("--requests") && !ParseInt(kv["--requests"], 1, 1000000, &a->requests)) {
    return "--requests must be an integer in [1, 1000000], got '" + kv["--requests"] + "'";
  }
  if (kv.count("--frames") && !ParseInt(kv["--frames"], 1, 1000, &a->frames)) {
    return "--frames must be an integer in [1, 1000], got '" + kv["--frames"] + "'";
  }
  if (kv.count("--cpu") && !ParseInt(kv["--cpu"], 0, CPU_SETSIZE - 1, &a->cpu)) {
    return "--cpu must be a core index in [0, " + std::to_string(CPU_SETSIZE - 1) + "], got '" + kv["--cpu"] + "'";
  }
  if (kv.count("--ompl-time-limit") && !ParseDouble(kv["--ompl-time-limit"], 1e-3, 60.0, &a->ompl_time_limit_s)) {
    return "--ompl-time-limit must be a number of seconds in [0.001, 60], got '" + kv["--ompl-time-limit"] + "'";
  }
  if (kv.count("--beam-prune") && !ParseDouble(kv["--beam-prune"], 1e-3, 1e6, &a->beam_prune)) {
    return "--beam-prune must be a number of nats in [0.001, 1e6], got '" + kv["--beam-prune"] + "'";
  }
  if (kv.count("--draft") && !ParseInt(kv["--draft"], 1, 63, &a->draft)) {
    return "--draft must be an integer in [1, 63], got '" + kv["--draft"] + "'";
  }
  if (kv.count("--beam") && !ParseInt(kv["--beam"], 1, 64, &a->beam)) {
    return "--beam must be an integer in [1, 64], got '" + kv["--beam"] + "'";
  }
  if (kv.count("--ort-compare-model")) {
    a->ort_compare_model = kv["--ort-compare-model"];
    if (a->ort_compare_model.empty()) return "--ort-compare-model must not be empty";
  }
  if (kv.count("--model")) {
    a->model = kv["--model"];
    if (a->model.empty()) return "--model must not be empty";
  }
  if (kv.count("--ompl-simplify") && !ParseDouble(kv["--ompl-simplify"], 0.0, 60.0, &a->ompl_simplify_s)) {
    return "--ompl-simplify must be a number of seconds in [0, 60], got '" + kv["--ompl-simplify"] + "'";
  }
  if (kv.count("--plan-log")) {
    a->plan_log = kv["--plan-log"];
    if (a->plan_log.empty()) return "--plan-log must not be empty";
  }
  if (kv.count("--python")) a->python = kv["--python"];
  return "";
}

Status PinToOneCore(int requested, int* cpu) {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof(allowed), &allowed) != 0) return Internal("sched_getaffinity failed");
  int chosen = -1;
  if (requested >= 0) {
    if (!CPU_ISSET(requested, &allowed)) {
      return InvalidArgument("--cpu " + std::to_string(requested) + " is not a core this process may run on");
    }
    chosen = requested;
  } else {
    for (int c = 0; c < CPU_SETSIZE && chosen < 0; ++c) {
      if (CPU_ISSET(c, &allowed)) chosen = c;
    }
  }
  if (chosen < 0) return Internal("no core in the affinity mask");
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(chosen, &one);
  if (sched_setaffinity(0, sizeof(one), &one) != 0) return Internal("sched_setaffinity failed");
  *cpu = chosen;
  return Status::Ok();
}

}  // namespace pathformer::bench
