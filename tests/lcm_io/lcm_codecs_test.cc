#include "pathformer/io/lcm_codecs.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

namespace pathformer {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void WriteBeInt32(std::vector<uint8_t>* bytes, size_t offset, int32_t v) {
  const uint32_t u = static_cast<uint32_t>(v);
  for (int i = 0; i < 4; ++i) (*bytes)[offset + i] = static_cast<uint8_t>(u >> (8 * (3 - i)));
}
int32_t ReadBeInt32(const std::vector<uint8_t>& bytes, size_t offset) {
  uint32_t u = 0;
  for (int i = 0; i < 4; ++i) u = (u << 8) | bytes[offset + i];
  return static_cast<int32_t>(u);
}

// Plain -> generated -> bytes -> generated -> plain.
template <typename Msg, typename Plain>
Plain RoundTrip(const Plain& in, std::vector<uint8_t>* bytes_out = nullptr) {
  Msg msg;
  const Status to = ToLcm(in, &msg);
  EXPECT_TRUE(to.ok()) << to.ToString();
  const std::vector<uint8_t> bytes = SerializeLcm(msg);
  EXPECT_FALSE(bytes.empty());
  Msg scratch;
  Plain out;
  const Status from = DecodeMessage(bytes.data(), bytes.size(), &scratch, &out);
  EXPECT_TRUE(from.ok()) << from.ToString();
  if (bytes_out) *bytes_out = bytes;
  return out;
}

// Every strict prefix of a valid message must be rejected, never crash.
template <typename Msg>
void ExpectPrefixesRejected(const std::vector<uint8_t>& bytes) {
  Msg msg;
  for (size_t n = 0; n < bytes.size(); ++n) {
    EXPECT_FALSE(ParseLcm(bytes.data(), n, &msg).ok()) << "prefix of " << n << " bytes accepted";
  }
  std::vector<uint8_t> longer = bytes;
  longer.push_back(0);
  EXPECT_FALSE(ParseLcm(longer.data(), longer.size(), &msg).ok()) << "trailing byte accepted";
}

// Random byte flips: decoding may fail or succeed, but must not crash, throw or hang.
template <typename Msg, typename Plain>
void FuzzBytes(const std::vector<uint8_t>& bytes, unsigned seed) {
  std::mt19937 rng(seed);
  Msg scratch;
  Plain out;
  for (int it = 0; it < 3000; ++it) {
    std::vector<uint8_t> b = bytes;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < flips; ++k) b[8 + rng() % (b.size() - 8)] = static_cast<uint8_t>(rng());  // keep the fingerprint
    (void)DecodeMessage(b.data(), b.size(), &scratch, &out);
  }
}

JointState SampleJointState() {
  JointState s;
  s.utime = 1700000000123456;
  s.position_rad = {0.1, -0.2, 1.5, -3.0, 2.0, 6.2};
  s.velocity_rad_s = {0.01, -0.5, 3.1, 0.0, -3.14, 1.0};
  s.gripper_closed = true;
  s.gripper_width_m = 0.012;
  s.holding_label = "smartphone";
  return s;
}

DepthFrame SampleDepthFrame(DepthEncoding encoding) {
  DepthFrame f;
  f.utime = 42;
  f.width = 5;
  f.height = 3;
  f.wire_encoding = encoding;
  f.intrinsics = {300.0, 301.0, 2.0, 1.0};
  f.T_base_camera = Eigen::Isometry3d::Identity();
  f.T_base_camera.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  f.T_base_camera.translation() = Eigen::Vector3d(0.6, -0.1, 0.8);
  f.depth_m = {0.5f, 1.2344f, 0.0f, 3.0f, 65.0f, 0.001f, 2.5f, 0.75f, 1.0f, 0.3337f, 0.8f, 0.9f, 1.1f, 1.9f, 0.25f};
  return f;
}

TEST(LcmCodecs, JointStateRoundTrip) {
  const JointState in = SampleJointState();
  std::vector<uint8_t> bytes;
  const JointState out = RoundTrip<pathformer_lcm::joint_state_t>(in, &bytes);
  EXPECT_EQ(out.utime, in.utime);
  EXPECT_EQ(out.position_rad, in.position_rad);
  EXPECT_EQ(out.velocity_rad_s, in.velocity_rad_s);
  EXPECT_EQ(out.gripper_closed, in.gripper_closed);
  EXPECT_EQ(out.gripper_width_m, in.gripper_width_m);
  EXPECT_EQ(out.holding_label, in.holding_label);
  ExpectPrefixesRejected<pathformer_lcm::joint_state_t>(bytes);
  FuzzBytes<pathformer_lcm::joint_state_t, JointState>(bytes, 1);
}

TEST(LcmCodecs, JointCommandRoundTripAndRejectsBadValues) {
  JointCommand in;
  in.utime = 7;
  in.seq = 123456789012;
  in.position_rad = {0, 0.5, 1, -1, 0.25, 3};
  in.velocity_rad_s = {0.1, 0.2, 0.3, -0.4, -0.5, 0.6};
  in.gripper = GripperCommand::kClose;
  std::vector<uint8_t> bytes;
  const JointCommand out = RoundTrip<pathformer_lcm::joint_command_t>(in, &bytes);
  EXPECT_EQ(out.seq, in.seq);
  EXPECT_EQ(out.position_rad, in.position_rad);
  EXPECT_EQ(out.velocity_rad_s, in.velocity_rad_s);
  EXPECT_EQ(out.gripper, GripperCommand::kClose);
  ExpectPrefixesRejected<pathformer_lcm::joint_command_t>(bytes);

  pathformer_lcm::joint_command_t msg;
  ASSERT_TRUE(ToLcm(in, &msg).ok());
  JointCommand decoded;
  msg.gripper = 3;
  EXPECT_FALSE(FromLcm(msg, &decoded).ok());
  msg.gripper = 0;
  msg.velocity_rad_s[4] = std::numeric_limits<double>::infinity();
  const Status s = FromLcm(msg, &decoded);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("velocity_rad_s[4]"), std::string::npos) << s.message();
  msg.velocity_rad_s[4] = 0.0;
  msg.position_rad[0] = 100.0;  // beyond any joint's travel
  EXPECT_FALSE(FromLcm(msg, &decoded).ok());
  msg.position_rad[0] = 0.0;
  msg.seq = -1;
  EXPECT_FALSE(FromLcm(msg, &decoded).ok());
}

TEST(LcmCodecs, NaNJointStateIsRejectedBothWays) {
  JointState in = SampleJointState();
  in.position_rad[2] = kNaN;
  pathformer_lcm::joint_state_t msg;
  EXPECT_FALSE(ToLcm(in, &msg).ok()) << "a NaN state must not go on the bus";
  ASSERT_TRUE(ToLcm(SampleJointState(), &msg).ok());
  msg.position_rad[2] = kNaN;
  JointState out;
  const Status s = DecodeMessage(SerializeLcm(msg).data(), SerializeLcm(msg).size(), &msg, &out);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("position_rad[2]"), std::string::npos) << s.message();
  msg.position_rad[2] = 0.0;
  msg.gripper_width_m = -0.01;
  EXPECT_FALSE(FromLcm(msg, &out).ok());
}

TEST(LcmCodecs, TaskRequestRoundTripAndValidation) {
  TaskRequest in;
  in.utime = 99;
  in.request_id = 17;
  in.instruction = "pickup smartphone > place in container";
  in.primitive = TaskPrimitive::kPickPlace;
  in.target_mm = Eigen::Vector3d(200, -230, 5);
  in.decoder = DecoderKind::kBeam;
  in.beam_width = 8;
  in.preempt = true;
  std::vector<uint8_t> bytes;
  const TaskRequest out = RoundTrip<pathformer_lcm::task_request_t>(in, &bytes);
  EXPECT_EQ(out.request_id, 17);
  EXPECT_EQ(out.instruction, in.instruction);
  EXPECT_EQ(out.primitive, TaskPrimitive::kPickPlace);
  EXPECT_EQ(out.target_mm, in.target_mm);
  EXPECT_EQ(out.decoder, DecoderKind::kBeam);
  EXPECT_EQ(out.beam_width, 8);
  EXPECT_TRUE(out.preempt);
  ExpectPrefixesRejected<pathformer_lcm::task_request_t>(bytes);
  FuzzBytes<pathformer_lcm::task_request_t, TaskRequest>(bytes, 2);

  pathformer_lcm::task_request_t msg;
  ASSERT_TRUE(ToLcm(in, &msg).ok());
  EXPECT_EQ(msg.decoder, "beam");
  TaskRequest d;
  msg.decoder = "sampling";
  EXPECT_FALSE(FromLcm(msg, &d).ok());
  msg.decoder = "wide_beam";  // the runtime's wide beam: its own width, both ways
  ASSERT_TRUE(FromLcm(msg, &d).ok());
  EXPECT_EQ(d.decoder, DecoderKind::kWideBeam);
  pathformer_lcm::task_request_t back;
  ASSERT_TRUE(ToLcm(d, &back).ok());
  EXPECT_EQ(back.decoder, "wide_beam");
  d.decoder = static_cast<DecoderKind>(3);
  EXPECT_FALSE(ToLcm(d, &back).ok());
  msg.decoder = "greedy";
  msg.primitive = 9;
  EXPECT_FALSE(FromLcm(msg, &d).ok());
  msg.primitive = pathformer_lcm::task_request_t::PRIMITIVE_PARSE;
  msg.instruction = "";
  EXPECT_FALSE(FromLcm(msg, &d).ok()) << "parse requests need an instruction";
  msg.instruction = "reach 200 -230 5";
  msg.beam_width = 0;
  EXPECT_FALSE(FromLcm(msg, &d).ok());
  msg.beam_width = 1;
  msg.target_mm[1] = kNaN;
  EXPECT_FALSE(FromLcm(msg, &d).ok());
  msg.target_mm[1] = 0;
  msg.request_id = 0;
  EXPECT_FALSE(FromLcm(msg, &d).ok());
  msg.request_id = 1;
  EXPECT_TRUE(FromLcm(msg, &d).ok());
}

TEST(LcmCodecs, DepthFrameUint16RoundTripQuantisesToMillimetres) {
  const DepthFrame in = SampleDepthFrame(DepthEncoding::kUint16Mm);
  std::vector<uint8_t> bytes;
  const DepthFrame out = RoundTrip<pathformer_lcm::depth_frame_t>(in, &bytes);
  ASSERT_EQ(out.width, 5);
  ASSERT_EQ(out.height, 3);
  ASSERT_EQ(out.depth_m.size(), in.depth_m.size());
  for (size_t i = 0; i < in.depth_m.size(); ++i) {
    EXPECT_NEAR(out.depth_m[i], std::round(in.depth_m[i] * 1000.0) / 1000.0, 1e-6) << i;
  }
  EXPECT_EQ(out.at(2, 0), 0.0f);
  EXPECT_NEAR(out.at(1, 0), 1.234f, 1e-6);
  EXPECT_TRUE(out.T_base_camera.isApprox(in.T_base_camera, 1e-12));
  EXPECT_EQ(out.intrinsics.fy, 301.0);
  EXPECT_EQ(out.wire_encoding, DepthEncoding::kUint16Mm);
  // Little-endian pixels on the wire: pixel 0 = 500 mm = 0x01f4.
  EXPECT_EQ(bytes[kDepthFrameDataSizeOffset + 4], 0xf4);
  EXPECT_EQ(bytes[kDepthFrameDataSizeOffset + 5], 0x01);
  EXPECT_EQ(ReadBeInt32(bytes, kDepthFrameDataSizeOffset), 5 * 3 * 2) << "offset constant out of date";
  ExpectPrefixesRejected<pathformer_lcm::depth_frame_t>(bytes);
  FuzzBytes<pathformer_lcm::depth_frame_t, DepthFrame>(bytes, 3);
}

TEST(LcmCodecs, DepthFrameFloatRoundTripIsExactAndMapsInvalidToZero) {
  DepthFrame in = SampleDepthFrame(DepthEncoding::kFloat32M);
  in.depth_m[3] = std::numeric_limits<float>::quiet_NaN();
  in.depth_m[4] = -1.0f;
  const DepthFrame out = RoundTrip<pathformer_lcm::depth_frame_t>(in, nullptr);
  for (size_t i = 0; i < in.depth_m.size(); ++i) {
    const float expected = (i == 3 || i == 4) ? 0.0f : in.depth_m[i];
    EXPECT_EQ(out.depth_m[i], expected) << i;
  }
}

TEST(LcmCodecs, DepthFrameRejectsInconsistentAndOversizeFrames) {
  pathformer_lcm::depth_frame_t msg;
  ASSERT_TRUE(ToLcm(SampleDepthFrame(DepthEncoding::kUint16Mm), &msg).ok());
  DepthFrame out;
  ASSERT_TRUE(FromLcm(msg, &out).ok());

  pathformer_lcm::depth_frame_t bad = msg;
  bad.encoding = pathformer_lcm::depth_frame_t::ENCODING_FLOAT32_M;  // 2 bytes per pixel held, 4 declared
  EXPECT_FALSE(FromLcm(bad, &out).ok());
  bad = msg;
  bad.encoding = 5;
  EXPECT_FALSE(FromLcm(bad, &out).ok());
  bad = msg;
  bad.width = 6;
  EXPECT_FALSE(FromLcm(bad, &out).ok());
  bad = msg;
  bad.width = 2000;
  bad.height = 2000;  // over the 1280x720 cap
  bad.data_size = 2000 * 2000 * 2;
  bad.data.assign(bad.data_size, 0);
  EXPECT_FALSE(FromLcm(bad, &out).ok());
  bad = msg;
  bad.fx = kNaN;
  EXPECT_FALSE(FromLcm(bad, &out).ok());
  bad = msg;
  bad.fy = 0.0;
  EXPECT_FALSE(FromLcm(bad, &out).ok());
  bad = msg;
  bad.T_base_camera_quaternion_xyzw[3] *= 2.0;
  EXPECT_FALSE(FromLcm(bad, &out).ok()) << "non-unit quaternion";
  bad = msg;
  bad.T_base_camera_position_m[0] = kNaN;
  EXPECT_FALSE(FromLcm(bad, &out).ok());

  // A hostile data_size on the wire is rejected before anything is allocated for it.
  std::vector<uint8_t> bytes = SerializeLcm(msg);
  pathformer_lcm::depth_frame_t scratch;
  for (int32_t declared : {std::numeric_limits<int32_t>::max(), -1, -2147483647 - 1, 31, 1280 * 720 * 4 + 1}) {
    std::vector<uint8_t> b = bytes;
    WriteBeInt32(&b, kDepthFrameDataSizeOffset, declared);
    EXPECT_FALSE(ParseLcm(b.data(), b.size(), &scratch).ok()) << declared;
  }
  // Wrong fingerprint: a joint state is not a depth frame.
  pathformer_lcm::joint_state_t js;
  ASSERT_TRUE(ToLcm(SampleJointState(), &js).ok());
  const std::vector<uint8_t> js_bytes = SerializeLcm(js);
  const Status s = ParseLcm(js_bytes.data(), js_bytes.size(), &scratch);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("fingerprint"), std::string::npos) << s.message();
}

TEST(LcmCodecs, DepthFrameCarriesAnAlignedColourImage) {
  DepthFrame in = SampleDepthFrame(DepthEncoding::kUint16Mm);
  in.color_rgb8.resize(static_cast<size_t>(in.width) * in.height * 3);
  for (size_t i = 0; i < in.color_rgb8.size(); ++i) in.color_rgb8[i] = static_cast<uint8_t>(17 * i + 3);
  std::vector<uint8_t> bytes;
  const DepthFrame out = RoundTrip<pathformer_lcm::depth_frame_t>(in, &bytes);
  EXPECT_EQ(out.color_rgb8, in.color_rgb8);
  EXPECT_TRUE(out.has_color());
  const DepthFrame none = RoundTrip<pathformer_lcm::depth_frame_t>(SampleDepthFrame(DepthEncoding::kUint16Mm), nullptr);
  EXPECT_FALSE(none.has_color());

  pathformer_lcm::depth_frame_t msg;
  ASSERT_TRUE(ToLcm(in, &msg).ok());
  EXPECT_EQ(msg.color_encoding, pathformer_lcm::depth_frame_t::COLOR_RGB8);
  DepthFrame scratch;
  pathformer_lcm::depth_frame_t bad = msg;
  bad.color_data.pop_back();
  bad.color_data_size -= 1;  // not width * height * 3
  const Status s = FromLcm(bad, &scratch);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("color_data_size"), std::string::npos) << s.message();
  bad = msg;
  bad.color_encoding = 7;
  EXPECT_FALSE(FromLcm(bad, &scratch).ok());
  bad = msg;
  bad.color_encoding = pathformer_lcm::depth_frame_t::COLOR_NONE;  // bytes held but "none" declared
  EXPECT_FALSE(FromLcm(bad, &scratch).ok());
  DepthFrame wrong = in;
  wrong.color_rgb8.resize(12);
  EXPECT_FALSE(ToLcm(wrong, &msg).ok()) << "a colour image of the wrong size is refused on the way out too";

  // A hostile color_data_size on the wire is rejected before the generated decoder allocates it.
  const size_t color_size_offset = kDepthFrameDataSizeOffset + 4 + static_cast<size_t>(in.width) * in.height * 2 + 1;
  pathformer_lcm::depth_frame_t parsed;
  for (int32_t declared : {std::numeric_limits<int32_t>::max(), -1, 1280 * 720 * 3 + 1}) {
    std::vector<uint8_t> b = bytes;
    WriteBeInt32(&b, color_size_offset, declared);
    EXPECT_FALSE(ParseLcm(b.data(), b.size(), &parsed).ok()) << declared;
  }
  FuzzBytes<pathformer_lcm::depth_frame_t, DepthFrame>(bytes, 5);
}

TEST(LcmCodecs, DetectionsRoundTripAndHostileCounts) {
  Detections in;
  in.utime = 5;
  for (int i = 0; i < 3; ++i) {
    Detection d;
    d.label = i == 0 ? "container" : "cube";
    d.position_m = Eigen::Vector3d(0.2 + i, -0.1, 0.025);
    d.size_m = Eigen::Vector3d(0.05, 0.05, 0.05 * (i + 1));
    d.confidence = 0.25f * (i + 1);
    d.colour = i == 1 ? "red" : "";  // "" = not known
    in.detections.push_back(d);
  }
  std::vector<uint8_t> bytes;
  const Detections out = RoundTrip<pathformer_lcm::detections_t>(in, &bytes);
  ASSERT_EQ(out.detections.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(out.detections[i].label, in.detections[i].label);
    EXPECT_EQ(out.detections[i].position_m, in.detections[i].position_m);
    EXPECT_EQ(out.detections[i].size_m, in.detections[i].size_m);
    EXPECT_EQ(out.detections[i].confidence, in.detections[i].confidence);
    EXPECT_EQ(out.detections[i].colour, in.detections[i].colour);
  }
  EXPECT_EQ(ReadBeInt32(bytes, kDetectionsCountOffset), 3) << "offset constant out of date";
  ExpectPrefixesRejected<pathformer_lcm::detections_t>(bytes);
  FuzzBytes<pathformer_lcm::detections_t, Detections>(bytes, 4);
  pathformer_lcm::detections_t scratch;
  for (int32_t n : {-1, 4, 1000000000}) {
    std::vector<uint8_t> b = bytes;
    WriteBeInt32(&b, kDetectionsCountOffset, n);
    EXPECT_FALSE(ParseLcm(b.data(), b.size(), &scratch).ok()) << n;
  }
  Detections bad = in;
  bad.detections[1].confidence = 1.5f;
  pathformer_lcm::detections_t msg;
  EXPECT_FALSE(ToLcm(bad, &msg).ok());
  bad = in;
  bad.detections[0].label.clear();
  EXPECT_FALSE(ToLcm(bad, &msg).ok());
  bad = in;
  bad.detections[2].colour.assign(100000, 'r');
  EXPECT_FALSE(ToLcm(bad, &msg).ok()) << "a colour longer than the string cap";
}

TEST(LcmCodecs, PlanRoundTripAndHostileCounts) {
  Plan in;
  in.utime = 11;
  in.request_id = 3;
  in.cells = {{10, 0, 5}, {10, 0, 6}, {11, 0, 6}, {11, 0, 6}, {11, -1, 6}};
  in.phases = {"approach", "approach", "approach", "lift", "lift"};
  in.waypoints_m = {{0.2, 0.0, 0.1}, {0.22, -0.02, 0.12}};
  in.used_fallback = true;
  std::vector<uint8_t> bytes;
  const Plan out = RoundTrip<pathformer_lcm::plan_t>(in, &bytes);
  EXPECT_EQ(out.cells, in.cells);
  EXPECT_EQ(out.phases, in.phases);
  ASSERT_EQ(out.waypoints_m.size(), 2u);
  EXPECT_EQ(out.waypoints_m[1], in.waypoints_m[1]);
  EXPECT_TRUE(out.used_fallback);
  EXPECT_EQ(ReadBeInt32(bytes, kPlanCellsCountOffset), 5) << "offset constant out of date";
  ExpectPrefixesRejected<pathformer_lcm::plan_t>(bytes);
  FuzzBytes<pathformer_lcm::plan_t, Plan>(bytes, 5);
  pathformer_lcm::plan_t scratch;
  for (int32_t n : {-5, 6, 100000, std::numeric_limits<int32_t>::max()}) {
    std::vector<uint8_t> b = bytes;
    WriteBeInt32(&b, kPlanCellsCountOffset, n);
    EXPECT_FALSE(ParseLcm(b.data(), b.size(), &scratch).ok()) << n;
  }
  const size_t n_waypoints_offset = kPlanCellsCountOffset + 4 + 12 * 5;
  EXPECT_EQ(ReadBeInt32(bytes, n_waypoints_offset), 2);
  std::vector<uint8_t> b = bytes;
  WriteBeInt32(&b, n_waypoints_offset, 1 << 30);
  EXPECT_FALSE(ParseLcm(b.data(), b.size(), &scratch).ok());

  Plan jump = in;
  jump.cells[2] = {13, 0, 6};
  pathformer_lcm::plan_t msg;
  EXPECT_FALSE(ToLcm(jump, &msg).ok()) << "cells must be 6-connected";
  Plan short_phases = in;
  short_phases.phases.pop_back();
  EXPECT_FALSE(ToLcm(short_phases, &msg).ok());
}

TEST(LcmCodecs, StatusAndEstopRoundTrip) {
  DaemonStatus st;
  st.utime = 1;
  st.state = DaemonState::kStoppedStaleState;
  st.request_id = 12;
  st.result = RequestResult::kFailed;
  st.error_message = "no joint state for 150 ms";
  st.log = "stopped";
  std::vector<uint8_t> bytes;
  const DaemonStatus st_out = RoundTrip<pathformer_lcm::status_t>(st, &bytes);
  EXPECT_EQ(st_out.state, DaemonState::kStoppedStaleState);
  EXPECT_EQ(st_out.result, RequestResult::kFailed);
  EXPECT_EQ(st_out.error_message, st.error_message);
  EXPECT_EQ(st_out.log, st.log);
  EXPECT_EQ(static_cast<int>(DaemonState::kStoppedStaleState), pathformer_lcm::status_t::STATE_STOPPED_STALE_STATE);
  EXPECT_EQ(static_cast<int>(RequestResult::kRejected), pathformer_lcm::status_t::RESULT_REJECTED);
  ExpectPrefixesRejected<pathformer_lcm::status_t>(bytes);
  FuzzBytes<pathformer_lcm::status_t, DaemonStatus>(bytes, 6);
  pathformer_lcm::status_t sm;
  ASSERT_TRUE(ToLcm(st, &sm).ok());
  sm.state = 6;
  DaemonStatus d;
  EXPECT_FALSE(FromLcm(sm, &d).ok());

  EStop e;
  e.utime = 2;
  e.engage = false;
  e.source = "pathformer_cmd";
  const EStop e_out = RoundTrip<pathformer_lcm::estop_t>(e, &bytes);
  EXPECT_FALSE(e_out.engage);
  EXPECT_EQ(e_out.source, "pathformer_cmd");
  ExpectPrefixesRejected<pathformer_lcm::estop_t>(bytes);
}

// Found by fuzzing: a string's length field of INT32_MIN (or 0, or any negative value) passed the
// generated decoder's "enough bytes left" check; proto_lcm/harden_generated.cmake refuses it.
// Without the fix, INT32_MIN reads ~2 GB past the buffer (a crash from one datagram).
TEST(LcmCodecs, NegativeOrZeroStringLengthsAreRefused) {
  EStop e;
  e.utime = 2;
  e.source = "operator";
  pathformer_lcm::estop_t m;
  ASSERT_TRUE(ToLcm(e, &m).ok());
  const std::vector<uint8_t> good = SerializeLcm(m);
  // fingerprint (8) + utime (8) + engage (1), then the string's int32 length.
  constexpr size_t kLen = 17;
  ASSERT_EQ(good[kLen + 3], 9);  // "operator" + NUL
  for (uint32_t len : {0x80000000u, 0xffffffffu, 0x00000000u, 0x80000001u}) {
    std::vector<uint8_t> bad = good;
    for (int k = 0; k < 4; ++k) bad[kLen + k] = static_cast<uint8_t>(len >> (24 - 8 * k));
    pathformer_lcm::estop_t scratch;
    EStop out;
    EXPECT_FALSE(DecodeMessage(bad.data(), bad.size(), &scratch, &out).ok()) << std::hex << len;
  }
  // A string with a NUL inside decodes in LCM but cannot be re-encoded to the same bytes: refused.
  std::vector<uint8_t> nul = good;
  nul[kLen + 4 + 2] = 0;
  pathformer_lcm::estop_t scratch;
  EStop out;
  EXPECT_FALSE(DecodeMessage(nul.data(), nul.size(), &scratch, &out).ok());
}

TEST(LcmCodecs, EnumValuesMatchTheLcmConstants) {
  using jc = pathformer_lcm::joint_command_t;
  using tr = pathformer_lcm::task_request_t;
  using df = pathformer_lcm::depth_frame_t;
  EXPECT_EQ(static_cast<int>(GripperCommand::kHold), jc::GRIPPER_HOLD);
  EXPECT_EQ(static_cast<int>(GripperCommand::kOpen), jc::GRIPPER_OPEN);
  EXPECT_EQ(static_cast<int>(GripperCommand::kClose), jc::GRIPPER_CLOSE);
  EXPECT_EQ(static_cast<int>(TaskPrimitive::kParse), tr::PRIMITIVE_PARSE);
  EXPECT_EQ(static_cast<int>(TaskPrimitive::kPickPlace), tr::PRIMITIVE_PICK_PLACE);
  EXPECT_EQ(static_cast<int>(DepthEncoding::kUint16Mm), df::ENCODING_UINT16_MM);
  EXPECT_EQ(static_cast<int>(DepthEncoding::kFloat32M), df::ENCODING_FLOAT32_M);
}

// Bytes written by the Python types (what the twin publishes) decode in C++.
TEST(LcmCodecs, DecodesBytesEncodedByThePythonTypes) {
  const std::string python = PATHFORMER_PYTHON;
  if (python.empty()) GTEST_SKIP() << "configure with -DPATHFORMER_PYTHON=<venv python> to run this test";
  const std::string script =
      "import sys; sys.path.insert(0, '" PATHFORMER_LCM_PY_DIR "'); import pathformer_lcm as t; "
      "m = t.joint_state_t(); m.utime = 5; m.position_rad = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]; "
      "m.velocity_rad_s = [0.0] * 6; m.gripper_closed = True; m.gripper_width_m = 0.02; "
      "m.holding_label = 'cup'; sys.stdout.buffer.write(m.encode())";
  const std::string cmd = python + " -c \"" + script + "\"";
  FILE* pipe = popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::vector<uint8_t> bytes;
  uint8_t buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), pipe)) > 0) bytes.insert(bytes.end(), buf, buf + n);
  ASSERT_EQ(pclose(pipe), 0) << cmd;
  pathformer_lcm::joint_state_t scratch;
  JointState out;
  const Status s = DecodeMessage(bytes.data(), bytes.size(), &scratch, &out);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(out.utime, 5);
  EXPECT_DOUBLE_EQ(out.position_rad[5], 0.6);
  EXPECT_TRUE(out.gripper_closed);
  EXPECT_EQ(out.holding_label, "cup");
}

}  // namespace
}  // namespace pathformer
