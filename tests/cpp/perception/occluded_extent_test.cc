#include "pathformer/perception/occluded_extent.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "pathformer/perception/rendered_frames.h"
#include "pathformer/perception/tabletop_perception.h"

namespace pathformer {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A camera 1 m above the table looking straight down (camera x = base x, camera y = base -y),
// 200 x 200 pixels, f = 200 px: a point at height h projects to u = 100 + 200 x / (1 - h).
struct DownCamera {
  std::vector<float> depth = std::vector<float>(200 * 200, 1.0f);  // the bare table
  DepthImageView View() const {
    DepthImageView v;
    v.width = v.height = 200;
    v.fx = v.fy = 200;
    v.cx = v.cy = 100;
    Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
    T_base_camera.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
    T_base_camera.translation() = Eigen::Vector3d(0, 0, 1);
    v.T_camera_base = T_base_camera.inverse();
    v.depth_m = depth.data();
    return v;
  }
  void Fill(int u0, int u1, int v0, int v1, float d) {
    for (int v = v0; v < v1; ++v)
      for (int u = u0; u < u1; ++u) depth[v * 200 + u] = d;
  }
};

ObjectGeometry Box(double x, double y, double l, double w, double h, double yaw = 0.0) {
  ObjectGeometry g;
  g.shape = ObjectShape::kBox;
  g.centre_base_m = Eigen::Vector3d(x, y, 0.5 * h);
  g.size_m = Eigen::Vector3d(l, w, h);
  g.yaw_rad = yaw;
  return g;
}

TEST(OccludedExtent, OnlyTheSideSomethingInFrontHidesIsOpen) {
  DownCamera cam;
  OccludedExtent ox;
  const TablePlane table;  // z = 0
  const ObjectGeometry g = Box(0, 0, 0.10, 0.05, 0.10);
  EXPECT_EQ(ox.OpenSides(cam.View(), table, g), 0) << "every side's surroundings are seen: a whole object";
  // Something 0.5 m from the camera just beyond the +x side (u = 100 + 200 x 0.058 / 0.9 = 113).
  cam.Fill(110, 117, 0, 200, 0.5f);
  EXPECT_EQ(ox.OpenSides(cam.View(), table, g), ObjectGeometry::kOpenLongPlus);
  // Dropouts tell nothing; a side beyond the image is open.
  DownCamera holes;
  holes.Fill(110, 117, 0, 200, 0.0f);
  EXPECT_EQ(ox.OpenSides(holes.View(), table, g), 0);
  EXPECT_EQ(ox.OpenSides(cam.View(), table, Box(0.39, 0, 0.10, 0.05, 0.10)) & ObjectGeometry::kOpenLongPlus,
            ObjectGeometry::kOpenLongPlus);
}

TEST(OccludedExtent, CompleteGrowsACutObjectToItsClassTowardsTheOpenSide) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  const ObjectClass& phone = cat.classes[cat.FindClass("smartphone")];  // 70-80 x 140-160 mm
  const ObjectClass& can = cat.classes[cat.FindClass("can")];          // 64-68 mm across
  // Half hidden across: 163 x 39 mm seen, +y open: 70 mm wide, the centre 15.5 mm towards +y.
  ObjectGeometry g = Box(0.1, 0.2, 0.163, 0.039, 0.012);
  g.open_sides = ObjectGeometry::kOpenShortPlus;
  OccludedExtent::Complete(phone, &g);
  EXPECT_NEAR(g.size_m.y(), 0.070, 1e-9);
  EXPECT_NEAR(g.size_m.x(), 0.163, 1e-9);
  EXPECT_NEAR(g.centre_base_m.y(), 0.2155, 1e-9);
  EXPECT_NEAR(g.centre_base_m.x(), 0.1, 1e-9);
  // Both ends open: grown, not moved.
  g = Box(0.1, 0.2, 0.163, 0.039, 0.012);
  g.open_sides = ObjectGeometry::kOpenShortPlus | ObjectGeometry::kOpenShortMinus;
  OccludedExtent::Complete(phone, &g);
  EXPECT_NEAR(g.size_m.y(), 0.070, 1e-9);
  EXPECT_NEAR(g.centre_base_m.y(), 0.2, 1e-9);
  // Cut along its length to 75 x 70 mm, -y open: the long side is the cut one. 140 mm long
  // along y, the centre 35 mm towards -y, size_m.x() still the long side (along yaw).
  g = Box(-0.26, -0.20, 0.075, 0.070, 0.012);
  g.open_sides = ObjectGeometry::kOpenShortMinus;
  OccludedExtent::Complete(phone, &g);
  EXPECT_NEAR(g.size_m.x(), 0.140, 1e-9);
  EXPECT_NEAR(g.size_m.y(), 0.075, 1e-9);
  EXPECT_NEAR(std::abs(g.yaw_rad), kPi / 2, 1e-9);
  EXPECT_NEAR(g.centre_base_m.y(), -0.235, 1e-9);
  EXPECT_TRUE(g.long_open() && !g.short_open()) << "the open side turns with the axes";
  // A crescent of a can: a cylinder of the seen diameter, centred under the hidden half.
  g = Box(0.0, 0.0, 0.064, 0.039, 0.113);
  g.open_sides = ObjectGeometry::kOpenShortMinus;
  OccludedExtent::Complete(can, &g);
  EXPECT_EQ(g.shape, ObjectShape::kCylinder);
  EXPECT_NEAR(g.size_m.x(), 0.064, 1e-9);
  EXPECT_NEAR(g.size_m.y(), 0.064, 1e-9);
  EXPECT_NEAR(g.centre_base_m.y(), -0.0125, 1e-9);
  // A phone's near-square piece whose fit looked round has the disc's axes, not the phone's:
  // not completed as a box until it is one (AsBox: its fitted rectangle).
  g = Box(-0.26, -0.20, 0.075, 0.075, 0.012);
  g.shape = ObjectShape::kCylinder;
  g.rect_size_m = Eigen::Vector2d(0.080, 0.070);
  g.rect_yaw_rad = 0.3;
  g.open_sides = ObjectGeometry::kOpenShortMinus;
  OccludedExtent::Complete(phone, &g);
  EXPECT_NEAR(g.centre_base_m.y(), -0.20, 1e-9);
  OccludedExtent::AsBox(&g);
  EXPECT_EQ(g.shape, ObjectShape::kBox);
  EXPECT_NEAR(g.size_m.x(), 0.080, 1e-9);
  EXPECT_NEAR(g.yaw_rad, 0.3, 1e-9);
  // Cut across both axes, and either could be the phone's long side: which way it goes is a guess.
  g = Box(-0.26, -0.20, 0.080, 0.070, 0.012);
  g.open_sides = ObjectGeometry::kOpenLongPlus | ObjectGeometry::kOpenShortMinus;
  OccludedExtent::Complete(phone, &g);
  EXPECT_NEAR(g.size_m.x(), 0.080, 1e-9);
  EXPECT_NEAR(g.centre_base_m.x(), -0.26, 1e-9);
  EXPECT_NEAR(g.centre_base_m.y(), -0.20, 1e-9);
  // No open side, or a class that does not explain it: as seen.
  g = Box(0.0, 0.0, 0.064, 0.039, 0.113);
  OccludedExtent::Complete(can, &g);
  EXPECT_EQ(g.shape, ObjectShape::kBox);
  EXPECT_NEAR(g.size_m.y(), 0.039, 1e-9);
  g.open_sides = ObjectGeometry::kOpenShortMinus;
  OccludedExtent::Complete(phone, &g);
  EXPECT_NEAR(g.size_m.y(), 0.039, 1e-9) << "a 113 mm tall phone";
}

TEST(OccludedExtent, PiecesAreOneObjectOnlyWhenTheGapBetweenThemIsHidden) {
  DownCamera cam;
  OccludedExtent ox;
  const TablePlane table;
  ObjectGeometry a = Box(0.0, 0.06, 0.08, 0.03, 0.10), b = Box(0.0, -0.06, 0.08, 0.03, 0.10);
  a.open_sides = ObjectGeometry::kOpenShortMinus;
  b.open_sides = ObjectGeometry::kOpenShortPlus;
  EXPECT_FALSE(ox.SameObjectBehind(cam.View(), table, a, b)) << "the table is seen between them";
  cam.Fill(0, 200, 90, 111, 0.4f);  // something tall across the gap (|y| < 0.045 at height 0.1)
  EXPECT_TRUE(ox.SameObjectBehind(cam.View(), table, a, b));
  ObjectGeometry lower = b;
  lower.size_m.z() = 0.06;
  EXPECT_FALSE(ox.SameObjectBehind(cam.View(), table, a, lower)) << "tops at different heights";
  ObjectGeometry red = a, green = b;
  red.has_color = green.has_color = true;
  red.mean_rgb[0] = 200, red.mean_rgb[1] = 30, red.mean_rgb[2] = 30;
  green.mean_rgb[0] = 30, green.mean_rgb[1] = 160, green.mean_rgb[2] = 40;
  EXPECT_FALSE(ox.SameObjectBehind(cam.View(), table, red, green)) << "colours apart";
  ObjectGeometry shaded = red;  // the same colour, darker (a side face in one piece)
  for (float& c : shaded.mean_rgb) c *= 0.7f;
  shaded.centre_base_m = b.centre_base_m;
  EXPECT_TRUE(ox.SameObjectBehind(cam.View(), table, red, shaded));
  ObjectGeometry closed = b;
  closed.open_sides = 0;
  EXPECT_FALSE(ox.SameObjectBehind(cam.View(), table, a, closed)) << "a whole object is no piece";
}

// The D3 trials' frames in which the target (or the anchor) stood partly hidden and the pipeline
// did not find it: a phone half behind a board, far out; a phone cut along its length; a cup, two
// cans; a carton that a bottle in front splits in two. Written by
// python -m pathformer.trials.frames --suite d3 --seed 0 --only 3,9,22,34,56,57 --frames-per-trial 1
const std::vector<RenderedFrame>& PartialFrames() {
  static const std::vector<RenderedFrame> frames = [] {
    std::vector<RenderedFrame> f;
    const Status s = LoadRenderedFrames(PATHFORMER_TEST_DATA "/perception_partial", &f);
    if (!s.ok()) ADD_FAILURE() << s.ToString();
    return f;
  }();
  return frames;
}

// The reported track nearest to truth object t within 6 cm, or nullptr.
const Track* NearestTrack(const std::vector<Track>& tracks, const TruthObject& t) {
  const Track* best = nullptr;
  double bd = 0.06;
  for (const Track& tr : tracks) {
    const double d = (tr.geometry.centre_base_m.head<2>() - t.centre_m.head<2>()).norm();
    if (tr.reported() && d < bd) {
      bd = d;
      best = &tr;
    }
  }
  return best;
}

TEST(OccludedExtent, PartlyHiddenTargetsOfTheTrialsAreFoundLabelledAndCentred) {
  const ObjectCatalogue& cat = ObjectCatalogue::Default();
  ASSERT_EQ(PartialFrames().size(), 6u);
  int found_without = 0;
  for (const RenderedFrame& f : PartialFrames()) {
    ASSERT_GE(f.target, 0);
    // Which object of the frame the trial could not ground: the target, or (d3/56) the other can
    // that "the soda can farthest from the kettle" has to be told from.
    int want = f.target;
    if (f.sequence == "d3/56") {
      for (size_t k = 0; k < f.objects.size(); ++k) {
        if (f.objects[k].label == "can" && f.objects[k].color == "blue") want = static_cast<int>(k);
      }
    }
    const TruthObject& t = f.objects[want];
    for (bool partial : {true, false}) {
      TabletopPerception::Config cfg;
      cfg.partial_views = partial;
      TabletopPerception p(cfg, cat);
      PerceptionFrame out;
      std::int64_t utime = 1'000'000;
      for (int k = 0; k < 4; ++k) ASSERT_TRUE(p.Process(f.View(utime += 100000), &out).ok()) << f.sequence;
      const Track* tr = NearestTrack(p.tracks(), t);
      const bool ok = tr != nullptr && tr->class_index >= 0 && cat.classes[tr->class_index].label == t.label &&
                      tr->confidence >= 0.5;
      if (!partial) {
        found_without += ok;
        continue;
      }
      ASSERT_TRUE(ok) << f.sequence << ": " << t.label << " " << t.color << " with " << t.visible_px
                      << " visible px not reported as such";
      EXPECT_LT(1000.0 * (tr->geometry.centre_base_m.head<2>() - t.centre_m.head<2>()).norm(), 8.0)
          << f.sequence << ": the footprint centre, mm (completed under the hidden part)";
    }
  }
  EXPECT_EQ(found_without, 0) << "without the open sides none of them is found";
}

}  // namespace
}  // namespace pathformer
