// The metadata check of a PathFormer step graph, apart from ONNX Runtime: the custom metadata
// strings (format, lattice, model_config, n_prefix, t_max, moves, phases, tasks, decode, ...) are
// validated against the runtime's lattice and vocabularies and read into PolicyModelInfo.
// OnnxPolicy reads the strings from the session and calls this; a fuzzer calls it directly.
#pragma once

#include <map>
#include <string>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"
#include "pathformer/policy/onnx_policy.h"

namespace pathformer {

// Metadata key -> value; a key the model lacks is absent.
using ModelMetadataMap = std::map<std::string, std::string>;

// info->has_remaining (read from the graph's outputs) must be set before the call: the decode
// metadata's value_weight depends on it. Errors are kFailedPrecondition naming the field.
Status ParseModelMetadata(const ModelMetadataMap& meta, const LatticeSpec& expected, PolicyModelInfo* info);

}  // namespace pathformer
