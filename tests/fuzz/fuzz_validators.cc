// The plain-struct validators of messages.h on structs filled field by field from the input (NaN,
// infinities, huge counts, long strings, out-of-range enums), as a sender's bug would make them.
// Oracle: what Validate accepts, ToLcm accepts and the bytes decode back (the encoder never puts
// on the bus what a receiver refuses).
#include <fuzzer/FuzzedDataProvider.h>

#include <cstdlib>
#include <limits>

#include "pathformer/io/lcm_codecs.h"

namespace pf = pathformer;

namespace {

double AnyDouble(FuzzedDataProvider& p) {
  switch (p.ConsumeIntegralInRange<int>(0, 7)) {
    case 0: return std::numeric_limits<double>::quiet_NaN();
    case 1: return std::numeric_limits<double>::infinity();
    case 2: return -std::numeric_limits<double>::infinity();
    case 3: return p.ConsumeFloatingPointInRange<double>(-3, 3);
    case 4: return p.ConsumeFloatingPointInRange<double>(-2000, 2000);
    case 5: return 0.0;
    default: return p.ConsumeFloatingPoint<double>();
  }
}

template <typename Plain, typename Msg>
void Check(const Plain& in) {
  if (!pf::Validate(in).ok()) return;
  Msg msg;
  if (!pf::ToLcm(in, &msg).ok()) std::abort();
  const std::vector<uint8_t> bytes = pf::SerializeLcm(msg);
  Msg scratch;
  Plain out;
  if (!pf::DecodeMessage(bytes.data(), bytes.size(), &scratch, &out).ok()) std::abort();
}

std::string AnyString(FuzzedDataProvider& p) {
  return p.ConsumeBool() ? p.ConsumeRandomLengthString(64) : std::string(p.ConsumeIntegralInRange<size_t>(0, 5000), 'a');
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider p(data, size);
  switch (p.ConsumeIntegralInRange<int>(0, 7)) {
    case 0: {
      pf::JointState m;
      m.utime = p.ConsumeIntegral<int64_t>();
      for (double& v : m.position_rad) v = AnyDouble(p);
      for (double& v : m.velocity_rad_s) v = AnyDouble(p);
      m.gripper_closed = p.ConsumeBool();
      m.gripper_width_m = AnyDouble(p);
      m.holding_label = AnyString(p);
      Check<pf::JointState, pathformer_lcm::joint_state_t>(m);
      break;
    }
    case 1: {
      pf::JointCommand m;
      m.utime = p.ConsumeIntegral<int64_t>();
      m.seq = p.ConsumeIntegral<int64_t>();
      for (double& v : m.position_rad) v = AnyDouble(p);
      for (double& v : m.velocity_rad_s) v = AnyDouble(p);
      m.gripper = static_cast<pf::GripperCommand>(p.ConsumeIntegralInRange<int>(-1, 3));
      Check<pf::JointCommand, pathformer_lcm::joint_command_t>(m);
      break;
    }
    case 2: {
      pf::TaskRequest m;
      m.utime = p.ConsumeIntegral<int64_t>();
      m.request_id = p.ConsumeIntegral<int64_t>();
      m.instruction = AnyString(p);
      m.primitive = static_cast<pf::TaskPrimitive>(p.ConsumeIntegralInRange<int>(-1, 5));
      m.target_mm = {AnyDouble(p), AnyDouble(p), AnyDouble(p)};
      m.decoder = static_cast<pf::DecoderKind>(p.ConsumeIntegralInRange<int>(-1, 2));
      m.beam_width = p.ConsumeIntegral<int>();
      m.preempt = p.ConsumeBool();
      Check<pf::TaskRequest, pathformer_lcm::task_request_t>(m);
      break;
    }
    case 3: {
      pf::DepthFrame m;
      m.utime = p.ConsumeIntegral<int64_t>();
      m.width = p.ConsumeIntegralInRange<int>(-2, 64);
      m.height = p.ConsumeIntegralInRange<int>(-2, 64);
      m.wire_encoding = static_cast<pf::DepthEncoding>(p.ConsumeIntegralInRange<int>(-1, 2));
      m.intrinsics = {AnyDouble(p), AnyDouble(p), AnyDouble(p), AnyDouble(p)};
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      if (p.ConsumeBool())
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 4; ++j) T(i, j) = AnyDouble(p);
      m.T_base_camera.matrix() = T;
      const size_t n = p.ConsumeBool() && m.width > 0 && m.height > 0 ? size_t(m.width) * m.height
                                                                    : p.ConsumeIntegralInRange<size_t>(0, 100);
      m.depth_m.resize(n);
      for (float& d : m.depth_m) d = static_cast<float>(AnyDouble(p));
      Check<pf::DepthFrame, pathformer_lcm::depth_frame_t>(m);
      break;
    }
    case 4: {
      pf::Detections m;
      m.utime = p.ConsumeIntegral<int64_t>();
      m.detections.resize(p.ConsumeIntegralInRange<size_t>(0, 300));
      for (pf::Detection& d : m.detections) {
        d.label = p.ConsumeRandomLengthString(16);
        d.position_m = {AnyDouble(p), AnyDouble(p), AnyDouble(p)};
        d.size_m = {AnyDouble(p), AnyDouble(p), AnyDouble(p)};
        d.confidence = static_cast<float>(AnyDouble(p));
        d.colour = p.ConsumeRandomLengthString(8);
      }
      Check<pf::Detections, pathformer_lcm::detections_t>(m);
      break;
    }
    case 5: {
      pf::Plan m;
      m.utime = p.ConsumeIntegral<int64_t>();
      m.request_id = p.ConsumeIntegral<int64_t>();
      const size_t n = p.ConsumeIntegralInRange<size_t>(0, 40);
      m.cells.resize(n);
      for (pf::Cell& c : m.cells) c = {p.ConsumeIntegral<int>(), p.ConsumeIntegral<int>(), p.ConsumeIntegral<int>()};
      m.waypoints_m.resize(p.ConsumeBool() ? n : p.ConsumeIntegralInRange<size_t>(0, 40));
      for (auto& w : m.waypoints_m) w = {AnyDouble(p), AnyDouble(p), AnyDouble(p)};
      m.phases.resize(p.ConsumeBool() ? n : p.ConsumeIntegralInRange<size_t>(0, 40));
      for (auto& s : m.phases) s = p.ConsumeRandomLengthString(12);
      m.used_fallback = p.ConsumeBool();
      Check<pf::Plan, pathformer_lcm::plan_t>(m);
      break;
    }
    case 6: {
      pf::DaemonStatus m;
      m.utime = p.ConsumeIntegral<int64_t>();
      m.state = static_cast<pf::DaemonState>(p.ConsumeIntegralInRange<int>(-1, 7));
      m.request_id = p.ConsumeIntegral<int64_t>();
      m.result = static_cast<pf::RequestResult>(p.ConsumeIntegralInRange<int>(-1, 5));
      m.error_message = AnyString(p);
      m.log = AnyString(p);
      Check<pf::DaemonStatus, pathformer_lcm::status_t>(m);
      break;
    }
    default: {
      pf::EStop m;
      m.utime = p.ConsumeIntegral<int64_t>();
      m.engage = p.ConsumeBool();
      m.source = AnyString(p);
      Check<pf::EStop, pathformer_lcm::estop_t>(m);
      break;
    }
  }
  return 0;
}
