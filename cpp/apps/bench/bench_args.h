// Flags of pathformer_bench and its one-core pinning.
#pragma once

#include <string>

#include "pathformer/common/status.h"

namespace pathformer::bench {

extern const char* const kUsage;

struct Args {
  std::string corpus, model, python;
  std::string ort_compare_model;  // --ort-compare-model: timed beside the ORT options  // python defaults to the build's PATHFORMER_PYTHON
  // seed 97: no shipped model was trained or tuned on it (training corpora 0-4, tuning 7, the
  // shipped-model test 11); seed 3 is a training corpus.
  int n = 300, seed = 97, requests = 100, frames = 30, kv_reps = 20, cpu = -1;
  double ompl_time_limit_s = 1.0;
  // OMPL's path simplifier budget per segment (0: raw RRTConnect paths only); it stops when it
  // converges, as MoveIt's simplification does within its remaining planning time.
  double ompl_simplify_s = 1.0;
  std::string plan_log;  // one JSON line per request and plan (--plan-log FILE); "" = none
  double beam_prune = 4.0;  // the pruned beam variants' threshold, nats
  int draft = -1;            // speculative draft length of every speculative decoder; -1 = the runtime's
  // Width of the beam decode variants (the JSON's decode.beam5* entries, decode.beam_width says
  // which); the planner's retry beam keeps the runtime's width.
  int beam = 5;
  bool quick = false;
  bool broad_phase = true;  // the runtime's collision broad phase (both planners)
  bool arm_mask = true;     // the runtime's planners plan on the arm-aware lattice mask
};

// "" on success, "help" for -h/--help, else the message for a bad flag or value.
std::string ParseArgs(int argc, char** argv, Args* args);

// Pins the process (its only thread so far: everything created later inherits the mask) to one
// core: `requested`, or the first core of the current affinity mask when negative.
Status PinToOneCore(int requested, int* cpu);

}  // namespace pathformer::bench
