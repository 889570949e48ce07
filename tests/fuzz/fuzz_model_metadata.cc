// The model-metadata check (cpp/src/policy/model_metadata.cc, which OnnxPolicy calls on a loaded
// session's custom metadata), without ONNX Runtime. Input: the metadata values in key order
// (format, lattice, model_config, n_prefix, t_max, moves, phases, tasks, decode,
// pathformer_version, urdf_sha256, task_config) separated by NUL bytes; an empty value is a key
// the model lacks. The first byte sets has_remaining. Oracle: accepted metadata is consistent
// (the runtime's lattice, head_dim * n_heads == d_model, t_max >= 1).
#include <cstdint>
#include <cstdlib>
#include <string>

#include "pathformer/policy/model_metadata.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* const kKeys[] = {"format", "lattice", "model_config", "n_prefix", "t_max", "moves",
                                      "phases", "tasks", "decode", "pathformer_version", "urdf_sha256",
                                      "task_config"};
  if (size < 1) return 0;
  pathformer::ModelMetadataMap meta;
  size_t k = 0, start = 1;
  for (size_t i = 1; i <= size && k < 12; ++i) {
    if (i == size || data[i] == 0) {
      if (i > start) meta[kKeys[k]] = std::string(reinterpret_cast<const char*>(data + start), i - start);
      ++k;
      start = i + 1;
    }
  }
  pathformer::PolicyModelInfo info;
  info.has_remaining = data[0] & 1;
  const pathformer::LatticeSpec expected = pathformer::DefaultLatticeSpec();  // the runtime's lattice
  const pathformer::Status s = pathformer::ParseModelMetadata(meta, expected, &info);
  if (!s.ok()) {
    if (s.message().empty()) std::abort();
    return 0;
  }
  if (!(info.lattice == expected) || info.t_max < 1 || info.n_heads < 1 || info.head_dim * info.n_heads != info.d_model)
    std::abort();
  return 0;
}
