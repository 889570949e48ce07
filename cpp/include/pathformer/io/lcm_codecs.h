// Codecs between the LCM wire types (generated from proto_lcm/*.lcm into pathformer_lcm::*) and the
// plain structs of messages.h. Part of the small library pathformer_lcm_io, never of pathformer_core.
//
// Two layers, both pure functions that never throw:
//   ParseLcm(bytes) -> generated struct: fingerprint, exact length and every declared array length
//     are checked against the buffer BEFORE the generated decoder allocates anything, so a hostile
//     count field cannot make it allocate gigabytes; exceptions of the generated code become Status.
//   FromLcm(generated) -> plain: enums, sizes, finiteness and the CodecLimits are checked; the first
//     violation is returned as kInvalidArgument naming the type and field. ToLcm validates the plain
//     struct the same way, so nothing invalid is ever put on the bus.
// DecodeMessage() chains both with a caller-owned scratch message, so a receive loop that keeps its
// scratch and output structs does not allocate once buffers have reached their steady size.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/io/messages.h"
#include "pathformer_lcm/depth_frame_t.hpp"
#include "pathformer_lcm/detections_t.hpp"
#include "pathformer_lcm/estop_t.hpp"
#include "pathformer_lcm/joint_command_t.hpp"
#include "pathformer_lcm/joint_state_t.hpp"
#include "pathformer_lcm/plan_t.hpp"
#include "pathformer_lcm/status_t.hpp"
#include "pathformer_lcm/task_request_t.hpp"

namespace pathformer {

// The bounds of messages.h apply to every decoded message.
using CodecLimits = MessageLimits;

// ---- Generated struct -> plain struct. *out is only meaningful when the Status is ok.
Status FromLcm(const pathformer_lcm::joint_state_t& msg, JointState* out, const CodecLimits& limits = {});
Status FromLcm(const pathformer_lcm::joint_command_t& msg, JointCommand* out, const CodecLimits& limits = {});
Status FromLcm(const pathformer_lcm::task_request_t& msg, TaskRequest* out, const CodecLimits& limits = {});
Status FromLcm(const pathformer_lcm::depth_frame_t& msg, DepthFrame* out, const CodecLimits& limits = {});
Status FromLcm(const pathformer_lcm::detections_t& msg, Detections* out, const CodecLimits& limits = {});
Status FromLcm(const pathformer_lcm::plan_t& msg, Plan* out, const CodecLimits& limits = {});
Status FromLcm(const pathformer_lcm::status_t& msg, DaemonStatus* out, const CodecLimits& limits = {});
Status FromLcm(const pathformer_lcm::estop_t& msg, EStop* out, const CodecLimits& limits = {});

// ---- Plain struct -> generated struct (consistent counts, ready for lcm::LCM::publish).
// Depth frames are written in in.wire_encoding (uint16: round to mm, beyond 65.535 m -> 0).
Status ToLcm(const JointState& in, pathformer_lcm::joint_state_t* msg, const CodecLimits& limits = {});
Status ToLcm(const JointCommand& in, pathformer_lcm::joint_command_t* msg, const CodecLimits& limits = {});
Status ToLcm(const TaskRequest& in, pathformer_lcm::task_request_t* msg, const CodecLimits& limits = {});
Status ToLcm(const DepthFrame& in, pathformer_lcm::depth_frame_t* msg, const CodecLimits& limits = {});
Status ToLcm(const Detections& in, pathformer_lcm::detections_t* msg, const CodecLimits& limits = {});
Status ToLcm(const Plan& in, pathformer_lcm::plan_t* msg, const CodecLimits& limits = {});
Status ToLcm(const DaemonStatus& in, pathformer_lcm::status_t* msg, const CodecLimits& limits = {});
Status ToLcm(const EStop& in, pathformer_lcm::estop_t* msg, const CodecLimits& limits = {});

// ---- Raw LCM bytes (fingerprint + payload, as in lcm::ReceiveBuffer) -> generated struct.
Status ParseLcm(const void* data, size_t size, pathformer_lcm::joint_state_t* msg, const CodecLimits& limits = {});
Status ParseLcm(const void* data, size_t size, pathformer_lcm::joint_command_t* msg, const CodecLimits& limits = {});
Status ParseLcm(const void* data, size_t size, pathformer_lcm::task_request_t* msg, const CodecLimits& limits = {});
Status ParseLcm(const void* data, size_t size, pathformer_lcm::depth_frame_t* msg, const CodecLimits& limits = {});
Status ParseLcm(const void* data, size_t size, pathformer_lcm::detections_t* msg, const CodecLimits& limits = {});
Status ParseLcm(const void* data, size_t size, pathformer_lcm::plan_t* msg, const CodecLimits& limits = {});
Status ParseLcm(const void* data, size_t size, pathformer_lcm::status_t* msg, const CodecLimits& limits = {});
Status ParseLcm(const void* data, size_t size, pathformer_lcm::estop_t* msg, const CodecLimits& limits = {});

// Bytes -> plain struct through a caller-owned scratch message (reused between calls).
template <typename Msg, typename Plain>
Status DecodeMessage(const void* data, size_t size, Msg* scratch, Plain* out,
                     const CodecLimits& limits = {}) {
  Status s = ParseLcm(data, size, scratch, limits);
  if (!s.ok()) return s;
  return FromLcm(*scratch, out, limits);
}

// Generated struct -> LCM bytes. Only for structs whose counts match their arrays (any struct that
// ToLcm filled or ParseLcm decoded); the generated encoder trusts the count fields.
template <typename Msg>
std::vector<uint8_t> SerializeLcm(const Msg& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  const int n = msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  if (n < 0) bytes.clear();
  return bytes;
}

// Byte offsets of the count fields in an encoded message (fingerprint included), valid because
// only fixed-size fields precede them. Checked against the generated encoder by the tests.
inline constexpr size_t kDepthFrameDataSizeOffset = 113;   // depth_frame_t.data_size
inline constexpr size_t kDetectionsCountOffset = 16;       // detections_t.n_detections
inline constexpr size_t kPlanCellsCountOffset = 24;        // plan_t.n_cells

}  // namespace pathformer
