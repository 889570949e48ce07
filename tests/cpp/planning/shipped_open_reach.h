// Test helpers: the shipped (embedded) model, and one reach in an empty lattice that it solves
// (about 30 moves from (12, -8, 12) to (10, 10, 3)). Header-only, shared by the planning tests.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "pathformer/planning/lattice_decoder.h"
#include "pathformer/policy/embedded_model.h"
#include "pathformer/policy/onnx_policy.h"

namespace pathformer::testing {

struct ShippedOpenReach {
  std::unique_ptr<OnnxPolicy> policy;
  std::vector<std::uint8_t> free;  // all free
  DecodeRequest request;           // request.free points at free
};

// Loads the embedded model with the default policy config; a failure is a test failure.
inline void LoadShippedPolicy(std::unique_ptr<OnnxPolicy>* policy) {
  const EmbeddedBytes bytes = EmbeddedModelBytes();
  const Status s = OnnxPolicy::LoadFromBytes(bytes.data, bytes.size, {}, policy);
  ASSERT_TRUE(s.ok()) << s.ToString();
}

// Loads the embedded model into r->policy and fills the request; a failure is a test failure.
inline void LoadShippedOpenReach(ShippedOpenReach* r) {
  ASSERT_NO_FATAL_FAILURE(LoadShippedPolicy(&r->policy));
  r->free.assign(r->policy->info().lattice.num_cells(), 1);
  r->request = DecodeRequest();
  r->request.free = &r->free;
  r->request.start = {12, -8, 12};
  r->request.waypoints = {{10, 10, 3}};
  r->request.phases = {PhaseId("reach")};
  r->request.task = TaskId("reach");
}

}  // namespace pathformer::testing
