// Writes a few valid encoded messages per LCM type into <dir>/fuzz_lcm_<type>/ (the seed corpora
// in tests/fuzz/corpus): `fuzz_make_lcm_seeds tests/fuzz/corpus`. Rerun after a .lcm changes.
#include <sys/stat.h>

#include <cstdio>
#include <string>

#include "pathformer/io/lcm_codecs.h"

namespace pf = pathformer;

namespace {

template <typename Msg, typename Plain>
int Write(const std::string& dir, const char* type, const std::string& name, const Plain& in) {
  Msg msg;
  const pf::Status s = pf::ToLcm(in, &msg);
  if (!s.ok()) {
    std::fprintf(stderr, "%s %s: %s\n", type, name.c_str(), s.message().c_str());
    return 1;
  }
  const std::string d = dir + "/fuzz_lcm_" + type;
  mkdir(d.c_str(), 0755);
  const std::vector<uint8_t> bytes = pf::SerializeLcm(msg);
  FILE* f = std::fopen((d + "/" + name).c_str(), "wb");
  if (f == nullptr) return 1;
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  int bad = 0;
  const int64_t t = 1766620800000000;
  pf::JointState js;
  js.utime = t;
  js.position_rad = {0.1, 0.5, 1.2, 0.0, 0.7, -0.3};
  js.holding_label = "cup";
  bad += Write<pathformer_lcm::joint_state_t>(dir, "joint_state_t", "holding_cup", js);
  js.holding_label = "";
  js.gripper_closed = true;
  bad += Write<pathformer_lcm::joint_state_t>(dir, "joint_state_t", "empty_closed", js);
  pf::JointCommand jc;
  jc.utime = t;
  jc.seq = 92;
  jc.position_rad = {0.1, 0.5, 1.2, 0.0, 0.7, -0.3};
  jc.velocity_rad_s = {0.01, 0.0, -0.02, 0.0, 0.0, 0.0};
  jc.gripper = pf::GripperCommand::kClose;
  bad += Write<pathformer_lcm::joint_command_t>(dir, "joint_command_t", "close", jc);
  pf::TaskRequest tr;
  tr.utime = t;
  tr.request_id = 7;
  tr.instruction = "pick up the red cup and place it in the container";
  bad += Write<pathformer_lcm::task_request_t>(dir, "task_request_t", "parse", tr);
  tr.instruction = "";
  tr.primitive = pf::TaskPrimitive::kReach;
  tr.target_mm = {200, -230, 5};
  tr.decoder = pf::DecoderKind::kBeam;
  tr.beam_width = 5;
  bad += Write<pathformer_lcm::task_request_t>(dir, "task_request_t", "reach_beam", tr);
  pf::DepthFrame df;
  df.utime = t;
  df.width = 4;
  df.height = 3;
  df.intrinsics = {600, 600, 2, 1.5};
  df.depth_m = {0.5f, 0.6f, 0.0f, 1.2f, 0.5f, 0.5f, 0.7f, 0.8f, 0.9f, 1.0f, 0.0f, 0.4f};
  bad += Write<pathformer_lcm::depth_frame_t>(dir, "depth_frame_t", "u16_4x3", df);
  df.wire_encoding = pf::DepthEncoding::kFloat32M;
  bad += Write<pathformer_lcm::depth_frame_t>(dir, "depth_frame_t", "f32_4x3", df);
  pf::Detections dets;
  dets.utime = t;
  dets.detections = {{"cup", {0.25, 0.1, 0.05}, {0.08, 0.08, 0.1}, 0.9f, "red"},
                     {"container", {0.3, 0.3, 0.045}, {0.22, 0.18, 0.09}, 0.95f, ""}};
  bad += Write<pathformer_lcm::detections_t>(dir, "detections_t", "two", dets);
  pf::Plan plan;
  plan.utime = t;
  plan.request_id = 7;
  plan.cells = {{10, -11, 1}, {10, -11, 2}};
  plan.waypoints_m = {{0.2, -0.22, 0.02}, {0.2, -0.22, 0.04}};
  plan.phases = {"reach", "reach"};
  bad += Write<pathformer_lcm::plan_t>(dir, "plan_t", "two_cells", plan);
  pf::DaemonStatus st;
  st.utime = t;
  st.state = pf::DaemonState::kExecuting;
  st.request_id = 7;
  st.error_message = "ambiguous: 2 red cups; say which";
  st.log = "plan 2 cells";
  bad += Write<pathformer_lcm::status_t>(dir, "status_t", "executing", st);
  pf::EStop es;
  es.utime = t;
  es.source = "operator";
  bad += Write<pathformer_lcm::estop_t>(dir, "estop_t", "engage", es);
  es.engage = false;
  bad += Write<pathformer_lcm::estop_t>(dir, "estop_t", "clear", es);
  return bad == 0 ? 0 : 1;
}
