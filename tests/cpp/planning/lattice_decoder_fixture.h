// Test helpers shared by the LatticeDecoder tests (lattice_decoder*_test.cc): the tiny model with
// its golden file as a fixture, the shipped model with its golden file, and path printing / turn
// counting. Header-only.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "pathformer/planning/lattice_decoder.h"
#include "../policy/golden_tiny.h"
#include "shipped_open_reach.h"

namespace pathformer::testing {

class LatticeDecoderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    golden_ = new GoldenTiny();
    ASSERT_TRUE(testing::LoadGoldenTiny(golden_));
    Status s = OnnxPolicy::LoadFromFile(testing::TinyModelPath(), {}, &policy_);
    ASSERT_TRUE(s.ok()) << s.ToString();
  }
  static void TearDownTestSuite() {
    policy_.reset();
    delete golden_;
  }
  static LatticeDecoder::Config Cfg(LatticeDecoder::Mode mode) {
    LatticeDecoder::Config c;
    c.mode = mode;
    c.t_max = golden_->t_max;
    c.beam = golden_->beam;
    c.speculative_draft = 0;  // one token per call unless a test asks for speculation
    return c;
  }
  inline static GoldenTiny* golden_ = nullptr;
  inline static std::unique_ptr<OnnxPolicy> policy_;
};

inline std::string Str(const std::vector<Cell>& p) {
  std::string s;
  for (const Cell& c : p) s += "(" + std::to_string(c[0]) + "," + std::to_string(c[1]) + "," + std::to_string(c[2]) + ")";
  return s;
}

// The embedded (shipped) model and its golden file (pathformer.golden on models/pathformer.onnx).
inline void LoadShippedWithGolden(std::unique_ptr<OnnxPolicy>* policy, std::unique_ptr<GoldenTiny>* golden) {
  ASSERT_NO_FATAL_FAILURE(testing::LoadShippedPolicy(policy));
  *golden = std::make_unique<GoldenTiny>();
  ASSERT_TRUE(testing::LoadGolden("golden_default.json", golden->get()));
}

// The shipped model's exported beam (every rule its metadata's default) up to t_max steps.
inline LatticeDecoder::Config ShippedBeamConfig(int t_max) {
  LatticeDecoder::Config c;
  c.t_max = t_max;
  c.mode = LatticeDecoder::Mode::kBeam;
  return c;
}

inline int Turns(const Cell& start, const std::vector<Cell>& path) {
  int turns = 0;
  for (std::size_t i = 1; i < path.size(); ++i) {
    const Cell& a = i >= 2 ? path[i - 2] : start;
    const Cell& b = path[i - 1];
    const Cell& c = path[i];
    turns += (b[0] - a[0] != c[0] - b[0]) || (b[1] - a[1] != c[1] - b[1]) || (b[2] - a[2] != c[2] - b[2]);
  }
  return turns;
}

}  // namespace pathformer::testing
