// One LCM message type end to end: raw bytes -> ParseLcm -> FromLcm (the daemon's and the twin's
// receive path). Compiled once per type (PF_LCM_TYPE / PF_PLAIN_TYPE, tests/fuzz/CMakeLists.txt).
// Oracles beyond "no crash, no sanitizer report": what decodes also validates, re-encodes (ToLcm
// accepts it) and decodes again, so the two directions of the codec agree on every input.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "pathformer/io/lcm_codecs.h"

#ifndef PF_LCM_TYPE
#error "define PF_LCM_TYPE (e.g. joint_state_t) and PF_PLAIN_TYPE (e.g. JointState)"
#endif

using Msg = pathformer_lcm::PF_LCM_TYPE;
using Plain = pathformer::PF_PLAIN_TYPE;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Msg scratch;  // reused like a receive loop's scratch message
  Plain out;
  const pathformer::Status s = pathformer::DecodeMessage(data, size, &scratch, &out);
  if (!s.ok()) {
    if (s.message().empty()) std::abort();  // every refusal says why
    return 0;
  }
  if (!pathformer::Validate(out).ok()) std::abort();
  Msg again;
  if (!pathformer::ToLcm(out, &again).ok()) std::abort();
  const std::vector<uint8_t> bytes = pathformer::SerializeLcm(again);
  if (bytes.empty()) std::abort();
  Msg scratch2;
  Plain out2;
  if (!pathformer::DecodeMessage(bytes.data(), bytes.size(), &scratch2, &out2).ok()) std::abort();
  return 0;
}
