// The perception thread: integrates the newest depth frame into the OctoMap (older frames are
// dropped and counted by the receive thread), recomputes the lattice free / occupied masks and
// publishes them as one snapshot; a held object is filtered out of the frame first.
#include "rt_daemon.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <fstream>

#include <octomap/OcTree.h>

#include "log.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/perception/depth_frame.h"
#include "pathformer/perception/grasp_monitor.h"
#include "pathformer/perception/lattice_occupancy.h"
#include "pathformer/perception/occupancy_map.h"
#include "pathformer/perception/robot_self_filter.h"
#include "pathformer/perception/tabletop_perception.h"
#include "pathformer/perception/tracked_detections.h"

namespace pathformer::rt {

void Daemon::PerceptionLoop() {
  while (!shutdown_) {
    std::unique_ptr<DepthMsg> msg;
    {
      std::unique_lock<std::mutex> lock(m_);
      depth_cv_.wait_for(lock, std::chrono::milliseconds(100), [&] { return depth_pending_ || shutdown_; });
      if (!depth_pending_) continue;
      msg = std::move(depth_pending_);
    }
    // Objects first, on the whole frame: a held object is still seen (moving with the gripper),
    // which is how the daemon finds a slip; the map below must not see it.
    if (tabletop_) PerceiveObjects(*msg);
    FilterHeldObject(msg.get());
    DepthFrame f;
    f.intrinsics = {msg->width, msg->height, msg->fx, msg->fy, msg->cx, msg->cy};
    f.encoding = msg->float32_m ? DepthEncoding::kFloat32Metres : DepthEncoding::kUint16Millimetres;
    f.data = msg->data.data();
    f.size_bytes = msg->data.size();
    f.T_base_camera = have_extrinsics_ ? T_base_camera_override_ : msg->T_base_camera;
    f.utime = msg->utime;
    const auto t0 = std::chrono::steady_clock::now();
    Status s = map_->Integrate(f);
    if (s.ok()) s = lattice_occ_->Update(*map_);
    if (!s.ok()) {
      LogLine("warn", "depth_rejected").str("error", s.message());
      PublishStatus(0, Result::kRejected, "depth frame: " + s.message(), "dropped");
      continue;
    }
    if (const char* dump = std::getenv("PATHFORMER_RT_DUMP_OCCUPIED")) {
      // Debugging aid: the latest occupied mask (num_cells bytes, flat lattice order).
      std::ofstream out(dump, std::ios::binary | std::ios::trunc);
      out.write(reinterpret_cast<const char*>(lattice_occ_->occupied().data()),
                static_cast<std::streamsize>(lattice_occ_->occupied().size()));
    }
    auto tree = std::make_shared<const octomap::OcTree>(map_->tree());
    auto free = std::make_shared<const std::vector<uint8_t>>(lattice_occ_->free());
    auto occupied = std::make_shared<const std::vector<uint8_t>>(lattice_occ_->occupied());
    const uint64_t n = ++counters_.depth_integrated;
    {
      std::lock_guard<std::mutex> lock(m_);
      snapshot_.free = free;
      snapshot_.occupied = occupied;
      snapshot_.tree = tree;
      snapshot_.version = n;
    }
    if (n == 1 || n % 100 == 0) {
      LogLine("info", "map").kv("frames", n).kv("dropped", counters_.depth_dropped.load())
          .kv("ms", std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  }
}

void Daemon::PerceiveObjects(const DepthMsg& msg) {
  const size_t px = static_cast<size_t>(msg.width) * msg.height;
  depth_m_.resize(px);  // keeps its capacity across frames
  const uint8_t* p = msg.data.data();
  for (size_t i = 0; i < px; ++i) {
    if (msg.float32_m) {
      float v;
      std::memcpy(&v, p + 4 * i, 4);  // little-endian wire = host (x86 / arm64)
      depth_m_[i] = v;
    } else {
      depth_m_[i] = 0.001f * static_cast<float>(p[2 * i] | (p[2 * i + 1] << 8));
    }
  }
  RgbdView v;
  v.width = msg.width;
  v.height = msg.height;
  v.fx = msg.fx;
  v.fy = msg.fy;
  v.cx = msg.cx;
  v.cy = msg.cy;
  v.T_base_camera = have_extrinsics_ ? T_base_camera_override_ : msg.T_base_camera;
  v.depth_m = depth_m_.data();
  v.depth_size = px;
  if (!msg.rgb.empty()) {
    v.rgb = msg.rgb.data();
    v.rgb_size = msg.rgb.size();
  }
  v.utime = msg.utime;
  if (self_filter_) {
    JointStateMsg js;  // the newest joint state; the filter's padding covers its age at arm speed
    if (JointState(&js, nullptr) && self_filter_->SetJoints(js.q).ok()) v.self_filter = self_filter_.get();
  }
  PerceptionFrame out;
  const Status s = tabletop_->Process(v, &out);
  if (!s.ok()) {
    // Not a malformed message (the frame decoded): a frame perception cannot use, e.g. no table
    // in view. The last detections stay; the first and every 100th are logged.
    if (tabletop_errors_++ % 100 == 0) LogLine("warn", "perception_frame").str("error", s.message());
    return;
  }
  if (tabletop_frames_.load() < 1000000) ++tabletop_frames_;
  if (grasp_) {
    // The grasp's outcome from this frame's tracks and the TCP at the newest joint state (the
    // frame is at most a camera period older; the monitor's bands allow for it).
    std::vector<GraspSighting> sightings;
    GraspSightings(tabletop_->tracks(), tabletop_->catalogue(), msg.utime, &sightings);
    JointStateMsg js;
    Eigen::Isometry3d T;
    const bool have_tcp = JointState(&js, nullptr) && model_->Forward(js.q, &T).ok();
    std::lock_guard<std::mutex> lock(grasp_m_);
    if (have_tcp && msg.utime > sightings_utime_) {
      const GraspVerdict before = grasp_->verdict();
      const Status g = grasp_->Update(msg.utime, T, sightings);
      if (!g.ok() && grasp_errors_++ % 100 == 0) LogLine("warn", "grasp_monitor").str("error", g.message());
      if (grasp_->verdict() != before) {
        LogLine("info", "grasp_verdict").str("verdict", GraspVerdictName(grasp_->verdict())).str("why", grasp_->why())
            .kv("lift_mm", grasp_->lift_m() * 1e3);
      }
    }
    sightings_ = std::move(sightings);
    sightings_utime_ = msg.utime;
  }
  std::vector<DetectionBox> boxes;
  ReportedBoxes(tabletop_->tracks(), tabletop_->catalogue(), &boxes);
  std::vector<DetectionMsg> dets;
  dets.reserve(boxes.size());
  for (const DetectionBox& b : boxes) {
    DetectionMsg d;
    d.label = b.label;
    d.position_m = b.position_m;
    d.size_m = b.size_m;
    d.confidence = b.confidence;
    d.colour = b.color;  // grounding needs it for "the red cup"
    dets.push_back(d);
  }
  // The reported set, logged when it changes (what the planner can name).
  std::string labels;
  for (const DetectionMsg& d : dets) labels += (labels.empty() ? "" : ",") + d.label;
  if (labels != tabletop_labels_) {
    tabletop_labels_ = labels;
    LogLine("info", "objects").kv("frames", tabletop_frames_.load()).kv("segments", static_cast<int>(out.objects.size()))
        .str("labels", labels);
  }
  // What it perceived goes on the bus (channels.perceived), for the operator's tools.
  std::vector<uint8_t> bytes;
  if (EncodeDetections(dets, msg.utime, &bytes).ok()) bus_.Publish(cfg_.channels.perceived, bytes);
  std::lock_guard<std::mutex> lock(m_);
  dets_ = std::move(dets);
}

void Daemon::FilterHeldObject(DepthMsg* msg) {
  // A carried object would leave a trail of obstacles in the map (and block the very path it
  // travels): returns inside a box around the gripper are dropped while it holds something.
  // Keyed on what the daemon believes is held (HeldLabel: its perceived grasp, or the oracle's).
  JointStateMsg js;
  if (!JointState(&js, nullptr)) return;
  const std::string held_label = HeldLabel();
  if (held_label.empty()) {
    held_box_label_.clear();
    return;
  }
  Eigen::Isometry3d T;
  if (!model_->Forward(js.q, &T).ok()) return;
  // At least 10 cm around the TCP and 22 cm below it; more for an object that reaches farther (a
  // book's ends, seen beside the gripper, left a trail that blocked every re-plan of its carry):
  // its perceived box, nearest the TCP, plus 4 cm (a slip shifts it up to 3 cm).
  Eigen::Vector3d reach_lo(0.10, 0.10, 0.22), reach_hi(0.10, 0.10, 0.06);
  {
    DetectionMsg held;
    std::vector<DetectionMsg> dets;
    {
      std::lock_guard<std::mutex> lock(m_);
      dets = dets_;
    }
    if (NearestIn(dets, held_label, T.translation().head<2>(), &held) < 0.10 && held.size_m.allFinite()) {
      const Eigen::Vector3d c = held.position_m - T.translation();
      for (int k = 0; k < 2; ++k) {
        reach_lo[k] = std::clamp(-(c[k] - held.size_m[k] / 2) + 0.04, reach_lo[k], 0.25);
        reach_hi[k] = std::clamp(c[k] + held.size_m[k] / 2 + 0.04, reach_hi[k], 0.25);
      }
      reach_lo[2] = std::clamp(-(c[2] - held.size_m[2] / 2) + 0.04, reach_lo[2], 0.40);
      held_box_label_ = held_label;
      held_box_lo_ = reach_lo;
      held_box_hi_ = reach_hi;
    } else if (held_box_label_ == held_label) {
      reach_lo = held_box_lo_;  // not seen this frame: it is still as big as when last seen
      reach_hi = held_box_hi_;
    }
  }
  const Eigen::Vector3d lo = T.translation() - reach_lo;
  const Eigen::Vector3d hi = T.translation() + reach_hi;
  const Eigen::Isometry3d& Tc = have_extrinsics_ ? T_base_camera_override_ : msg->T_base_camera;
  const int n = msg->width * msg->height;
  int dropped = 0;
  for (int i = 0; i < n; ++i) {
    double d = 0.0;
    if (msg->float32_m) {
      float v;
      std::memcpy(&v, msg->data.data() + 4 * i, 4);
      d = v;
    } else {
      uint16_t v;
      std::memcpy(&v, msg->data.data() + 2 * i, 2);
      d = v * 1e-3;
    }
    if (!(d > 0.0) || !std::isfinite(d)) continue;
    const int u = i % msg->width, v = i / msg->width;
    const Eigen::Vector3d p = Tc * Eigen::Vector3d((u - msg->cx) / msg->fx * d, (v - msg->cy) / msg->fy * d, d);
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) {
      std::memset(msg->data.data() + (msg->float32_m ? 4 : 2) * i, 0, msg->float32_m ? 4 : 2);
      ++dropped;
    }
  }
  (void)dropped;
}

}  // namespace pathformer::rt
