#include "pathformer/perception/tabletop_perception.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "pathformer/perception/rendered_frames.h"

namespace pathformer {
namespace {

constexpr int kMinVisiblePx = 150;  // at 320x240: objects with fewer depth pixels are not judged

const std::vector<RenderedFrame>& Frames() {
  static const std::vector<RenderedFrame> frames = [] {
    std::vector<RenderedFrame> f;
    const Status s = LoadRenderedFrames(PATHFORMER_TEST_DATA "/perception", &f);
    if (!s.ok()) ADD_FAILURE() << s.ToString();
    return f;
  }();
  return frames;
}

// The nearest detection (footprint centre) to a truth object, or nullptr beyond 5 cm.
const FrameObject* Nearest(const std::vector<FrameObject>& objs, const TruthObject& t) {
  const FrameObject* best = nullptr;
  double bd = 0.05;
  for (const FrameObject& o : objs) {
    const double d = (o.geometry.centre_base_m.head<2>() - t.centre_m.head<2>()).norm();
    if (d < bd) {
      bd = d;
      best = &o;
    }
  }
  return best;
}

TEST(TabletopPerception, FindsLabelsAndLocatesTheObjectsOfRenderedScenes) {
  ASSERT_GE(Frames().size(), 3u);
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  int judged = 0, found = 0, labelled = 0, coloured = 0;
  std::vector<double> err_mm;
  for (const RenderedFrame& f : Frames()) {
    TabletopPerception p;
    PerceptionFrame out;
    const Status s = p.Process(f.View(), &out);
    ASSERT_TRUE(s.ok()) << f.level << ": " << s.ToString();
    EXPECT_NEAR(out.plane.offset_m, 0.0, 0.002);
    for (const TruthObject& t : f.objects) {
      if (t.visible_px < kMinVisiblePx) continue;
      ++judged;
      const FrameObject* o = Nearest(out.objects, t);
      if (o == nullptr) continue;
      ++found;
      labelled += o->label.class_index >= 0 && cat.classes[o->label.class_index].label == t.label;
      coloured += o->label.color.index >= 0 && cat.colors[o->label.color.index].name == t.color;
      err_mm.push_back(1000.0 * (o->geometry.centre_base_m - t.centre_m).norm());
    }
  }
  ASSERT_GT(judged, 15);
  EXPECT_GE(found, 0.85 * judged) << found << " of " << judged;
  EXPECT_GE(labelled, 0.7 * found) << labelled << " of " << found;
  EXPECT_GE(coloured, 0.8 * found) << coloured << " of " << found;
  std::sort(err_mm.begin(), err_mm.end());
  EXPECT_LT(err_mm[err_mm.size() / 2], 15.0) << "median centre error, mm";
}

TEST(TabletopPerception, TrackingConfirmsAStaticSceneAndKeepsAnOccludedObject) {
  const RenderedFrame& f = Frames()[0];
  TabletopPerception p;
  PerceptionFrame out;
  std::int64_t utime = 1'000'000;
  for (int k = 0; k < 4; ++k) ASSERT_TRUE(p.Process(f.View(utime += 100000), &out).ok());
  int reported = 0;
  for (const Track& t : p.tracks()) reported += t.reported();
  ASSERT_GE(reported, 1);
  // Something close to the camera in front of the first reported track: it stays, occluded.
  const Track* target = nullptr;
  for (const Track& t : p.tracks()) if (t.reported()) { target = &t; break; }
  const int id = target->id;
  const Eigen::Vector3d top = target->geometry.centre_base_m + Eigen::Vector3d(0, 0, 0.5 * target->geometry.size_m.z());
  const Eigen::Vector3d pc = f.T_base_camera.inverse() * top;
  const int u0 = static_cast<int>(f.fx * pc.x() / pc.z() + f.cx), v0 = static_cast<int>(f.fy * pc.y() / pc.z() + f.cy);
  RenderedFrame hidden = f;
  for (int v = std::max(0, v0 - 30); v < std::min(f.height, v0 + 30); ++v)
    for (int u = std::max(0, u0 - 30); u < std::min(f.width, u0 + 30); ++u) hidden.depth_m[v * f.width + u] = 0.3f;
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(p.Process(hidden.View(utime += 100000), &out).ok());
  bool kept = false;
  for (const Track& t : p.tracks()) {
    if (t.id == id) {
      kept = t.state == TrackState::kOccluded && t.reported();
    }
  }
  EXPECT_TRUE(kept) << "the hidden object is reported as occluded at its last pose";
}

TEST(TabletopPerception, BadFramesAreErrorsAndLeaveTheTrackerAlone) {
  const RenderedFrame& f = Frames()[0];
  TabletopPerception p;
  PerceptionFrame out;
  ASSERT_TRUE(p.Process(f.View(100000), &out).ok());
  const size_t tracks = p.tracks().size();

  RgbdView v = f.View(200000);
  v.depth_m = nullptr;
  EXPECT_EQ(p.Process(v, &out).code(), StatusCode::kInvalidArgument);
  v = f.View(200000);
  v.depth_size = 0;
  EXPECT_EQ(p.Process(v, &out).code(), StatusCode::kInvalidArgument);

  std::vector<float> zeros(f.depth_m.size(), 0.0f), nans(f.depth_m.size(), std::numeric_limits<float>::quiet_NaN());
  v = f.View(200000);
  v.depth_m = zeros.data();
  Status s = p.Process(v, &out);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("empty frame"), std::string::npos) << s.message();
  v.depth_m = nans.data();
  EXPECT_EQ(p.Process(v, &out).code(), StatusCode::kInvalidArgument);

  v = f.View(200000);
  v.rgb_size -= 3;  // a colour image of the wrong size
  s = p.Process(v, &out);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("colour"), std::string::npos) << s.message();

  v = f.View(200000);
  v.fx = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(p.Process(v, &out).ok());
  v = f.View(200000);
  v.T_base_camera.matrix()(0, 0) = 3.0;
  EXPECT_FALSE(p.Process(v, &out).ok());

  // No table: the camera looking at a wall 0.5 m away (every pixel at the same depth).
  std::vector<float> wall(f.depth_m.size(), 0.5f);
  v = f.View(200000);
  v.depth_m = wall.data();
  v.T_base_camera = Eigen::Isometry3d::Identity();
  v.T_base_camera.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                             Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  v.T_base_camera.translation() = Eigen::Vector3d(0.0, 0.0, 0.3);
  s = p.Process(v, &out);
  EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.ToString();
  EXPECT_NE(s.message().find("no table"), std::string::npos) << s.message();

  EXPECT_EQ(p.tracks().size(), tracks) << "errors never touch the tracker";
  EXPECT_FALSE(p.Process(f.View(300000), nullptr).ok());
  // Depth only (no colour) still works.
  EXPECT_TRUE(p.Process(f.View(400000, false), &out).ok());
  EXPECT_FALSE(out.objects.empty());
}

}  // namespace
}  // namespace pathformer
