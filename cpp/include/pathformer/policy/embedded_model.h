// The policy model linked into the binary at build time (cpp/CMakeLists.txt embeds
// models/pathformer.onnx, or tests/data/tiny_model.onnx with a warning while no trained model
// exists), so the runtime needs no side file. Apps take `--model PATH` to override it.
#pragma once

#include <cstddef>
#include <cstdint>

namespace pathformer {

struct EmbeddedBytes {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

// The embedded ONNX bytes (static storage, never null for a normal build).
EmbeddedBytes EmbeddedModelBytes();
// Path of the file that was embedded, as seen at configure time (for logs and --version).
const char* EmbeddedModelSource();

}  // namespace pathformer
