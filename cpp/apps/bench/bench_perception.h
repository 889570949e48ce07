// `pathformer_bench perception --frames DIR [--repeat N] [--cpu C] [--no-color] [--stride S]`:
// the tabletop perception on rendered frames with known truth (python -m
// pathformer.sim.render_frames): accuracy by clutter level and time per frame on one core.
#pragma once

namespace pathformer::bench {

// argv[0] is "perception". Prints one JSON object; returns the process exit code.
int RunPerceptionBench(int argc, char** argv);

}  // namespace pathformer::bench
