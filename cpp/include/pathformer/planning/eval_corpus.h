// Reading an evaluation corpus written by `pathformer corpus` (python_train/pathformer/corpus.py):
//   DIR/manifest.json       {"format": "pathformer-corpus", "seed", "lattice", ...}
//   DIR/trajectories.jsonl  {"id", "scene", "split", "task", "start", "waypoints": [{"cell",
//                            "phase"}...], "path"} per line
//   DIR/scenes.npz          zip of free.npy / occupied.npy, bool [S, sx, sy, sz] (C order)
//   DIR/scenes.jsonl        {"scene", "split", "density", ...} per line (optional here)
// The .npz reader handles stored and deflated entries (zlib) and .npy format 1.x/2.x headers.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"

namespace pathformer {

// A boolean / uint8 .npy array: shape and raw bytes (one per element, C order).
struct NpyBytes {
  std::vector<std::int64_t> shape;
  std::vector<std::uint8_t> data;
};

// Reads the member `name` (e.g. "free.npy") of a .npz archive. Accepts dtype |b1, |u1, |i1.
Status ReadNpzMember(const std::string& npz_path, const std::string& name, NpyBytes* out);
// Parses .npy bytes (the content of one archive member).
Status ParseNpy(const std::vector<std::uint8_t>& bytes, NpyBytes* out);

struct CorpusWaypoint {
  Cell cell{};
  std::string phase;
};

struct CorpusTrajectory {
  nlohmann::json id;  // as written (an integer for generated corpora)
  int scene = 0;
  std::string split;
  std::string task;
  Cell start{};
  std::vector<CorpusWaypoint> waypoints;
  std::vector<Cell> path;  // expert path, start excluded
};

struct EvalCorpus {
  nlohmann::json manifest;
  LatticeSpec lattice;
  std::vector<std::vector<std::uint8_t>> free;  // per scene, flat lattice order, 1 = free
  std::vector<CorpusTrajectory> trajectories;  // of the requested split, file order
  std::map<int, std::string> density;          // scene -> clutter level (scenes.jsonl)
};

// split: "train", "val" or "all". Errors name the file and line at fault.
Status LoadEvalCorpus(const std::string& dir, const std::string& split, EvalCorpus* corpus);

}  // namespace pathformer
