#include "pathformer/perception/occupancy_map.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "perception_test_util.h"

namespace pathformer {
namespace {

using test::StandardCamera;

// A 10 x 10 x 12.5 cm box in front of the standard camera (faces inside lattice cells).
const SyntheticBox kBoxA{{0.195, -0.045, 0.0}, {0.305, 0.045, 0.125}};
const SyntheticBox kBoxB{{0.195, 0.155, 0.0}, {0.305, 0.245, 0.125}};

struct Rendered {
  std::vector<std::uint8_t> buffer;
  DepthFrame frame;
};

Rendered Render(const std::vector<SyntheticBox>& boxes, int w = 640, int h = 480,
                DepthEncoding enc = DepthEncoding::kUint16Millimetres,
                const SyntheticScene* base = nullptr) {
  SyntheticScene scene = base ? *base : SyntheticScene{};
  scene.boxes = boxes;
  Rendered r;
  const PinholeIntrinsics k = MakeIntrinsics(w, h, 60.0 * M_PI / 180.0);
  EXPECT_TRUE(RenderDepth(scene, k, StandardCamera(), enc, &r.buffer, &r.frame).ok());
  return r;
}

std::unique_ptr<OccupancyMap> MakeMap(const OccupancyMap::Config& config = {}) {
  std::unique_ptr<OccupancyMap> map;
  const Status s = OccupancyMap::Create(config, &map);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return map;
}

// The points the map saw in `frame` (it reads them once and keeps none): the same back-projection.
DepthPoints PointsOf(const OccupancyMap::Config& c, const DepthFrame& frame) {
  DepthToPoints d2p(OccupancyMap::DepthConfig(c));
  EXPECT_TRUE(d2p.Process(frame).ok());
  return d2p.points();
}

std::set<std::tuple<int, int, int>> OccupiedKeys(const octomap::OcTree& tree) {
  std::set<std::tuple<int, int, int>> keys;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    keys.insert({it.getKey()[0], it.getKey()[1], it.getKey()[2]});
  }
  return keys;
}

TEST(OccupancyMapTest, RejectsBadConfig) {
  std::unique_ptr<OccupancyMap> map;
  OccupancyMap::Config c;
  c.resolution_m = 0.0;
  EXPECT_FALSE(OccupancyMap::Create(c, &map).ok());
  c = {};
  c.prob_hit = 0.4;
  EXPECT_FALSE(OccupancyMap::Create(c, &map).ok());
  c = {};
  c.clamping_thres_max = 0.4;
  EXPECT_FALSE(OccupancyMap::Create(c, &map).ok());
  c = {};
  c.max_range_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(OccupancyMap::Create(c, &map).ok());
  c = {};
  c.stride = 0;
  EXPECT_FALSE(OccupancyMap::Create(c, &map).ok());
  EXPECT_EQ(map, nullptr);
  EXPECT_TRUE(OccupancyMap::Create(OccupancyMap::Config{}, &map).ok());
  EXPECT_TRUE(map->tree().getResolution() == 0.02);
}

TEST(OccupancyMapTest, BoxIsOccupiedSpaceInFrontIsFreeTableIsNot) {
  auto map = MakeMap();
  const Rendered r = Render({kBoxA});
  ASSERT_TRUE(map->Integrate(r.frame).ok());
  EXPECT_GT(map->last_stats().num_hits, 1000);
  EXPECT_GT(map->last_stats().num_free_updates, 1000);
  // Front face (x = 0.305, facing the camera) and top face.
  EXPECT_EQ(map->Query({0.30, 0.0, 0.06}), VoxelState::kOccupied);
  EXPECT_EQ(map->Query({0.24, 0.0, 0.12}), VoxelState::kOccupied);
  // The bottom layer of the front face (z in [0.005, 0.01] is above the table margin).
  EXPECT_EQ(map->Query({0.30, 0.0, 0.0}), VoxelState::kOccupied);
  // Between the camera and the box, and the table away from the box.
  EXPECT_EQ(map->Query({0.40, 0.0, 0.06}), VoxelState::kFree);
  EXPECT_EQ(map->Query({0.40, 0.20, 0.0}), VoxelState::kFree);
  EXPECT_EQ(map->Query({0.10, 0.30, 0.0}), VoxelState::kFree);
  // Every non-table return lies in an occupied voxel (the map's own key computation agrees with
  // octomap's search).
  int checked = 0;
  for (const Eigen::Vector3f& p : PointsOf(map->config(), r.frame).points_base) {
    if (p.z() < 0.005f) continue;
    ASSERT_EQ(map->Query(p.cast<double>()), VoxelState::kOccupied) << p.transpose();
    ++checked;
  }
  EXPECT_EQ(checked, map->last_stats().num_hits);
  // The box's shadow on the table and its inside are never seen.
  EXPECT_EQ(map->Query({0.12, 0.0, 0.02}), VoxelState::kUnknown);
  EXPECT_EQ(map->Query({0.24, 0.0, 0.06}), VoxelState::kUnknown);
}

TEST(OccupancyMapTest, MovedBoxIsClearedAfterAFewFrames) {
  auto map = MakeMap();
  const Rendered a = Render({kBoxA});
  const Rendered b = Render({kBoxB});
  for (int i = 0; i < 8; ++i) ASSERT_TRUE(map->Integrate(a.frame).ok());
  const Eigen::Vector3d front_a(0.30, 0.0, 0.06), top_a(0.24, 0.0, 0.12);
  ASSERT_EQ(map->Query(front_a), VoxelState::kOccupied);
  // A new obstacle shows at once; one frame of misses does not clear a saturated voxel ...
  ASSERT_TRUE(map->Integrate(b.frame).ok());
  EXPECT_EQ(map->Query(front_a), VoxelState::kOccupied);
  EXPECT_EQ(map->Query({0.30, 0.20, 0.06}), VoxelState::kOccupied);
  // ... ceil(logit(0.9) / -logit(0.4)) = 6 do.
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(map->Integrate(b.frame).ok());
  EXPECT_EQ(map->Query(front_a), VoxelState::kFree);
  EXPECT_EQ(map->Query(top_a), VoxelState::kFree);
  EXPECT_EQ(map->Query({0.30, 0.0, 0.0}), VoxelState::kFree);  // bottom layer via table returns
  EXPECT_EQ(map->Query({0.24, 0.0, 0.06}), VoxelState::kFree);  // the old inside, now seen
  EXPECT_EQ(map->Query({0.30, 0.20, 0.06}), VoxelState::kOccupied);
}

TEST(OccupancyMapTest, InvalidDepthIsIgnored) {
  auto map = MakeMap();
  Rendered r = Render({kBoxA}, 64, 48, DepthEncoding::kFloat32Metres);
  // Overwrite every pixel with junk: 0, NaN, negative, too close.
  const float junk[] = {0.0f, std::numeric_limits<float>::quiet_NaN(), -0.5f, 0.01f,
                        -std::numeric_limits<float>::infinity()};
  for (std::size_t i = 0; i < r.buffer.size() / 4; ++i) {
    std::memcpy(r.buffer.data() + 4 * i, &junk[i % 5], 4);
  }
  ASSERT_TRUE(map->Integrate(r.frame).ok());
  EXPECT_EQ(map->last_stats().num_hits, 0);
  EXPECT_EQ(map->last_stats().num_rays, 0);
  EXPECT_EQ(map->tree().size(), 0u);
}

TEST(OccupancyMapTest, BadFramesAreErrorsAndLeaveTheMapUnchanged) {
  auto map = MakeMap();
  const Rendered r = Render({kBoxA}, 64, 48);
  ASSERT_TRUE(map->Integrate(r.frame).ok());
  const std::size_t size_before = map->tree().size();
  DepthFrame bad = r.frame;
  bad.size_bytes = 17;
  EXPECT_EQ(map->Integrate(bad).code(), StatusCode::kInvalidArgument);
  bad = r.frame;
  bad.intrinsics.fy = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(map->Integrate(bad).code(), StatusCode::kInvalidArgument);
  bad = r.frame;
  bad.T_base_camera.translation().z() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(map->Integrate(bad).ok());
  bad = r.frame;
  bad.T_base_camera.translation().x() = 1e6;  // outside the octree's +-655 m
  EXPECT_EQ(map->Integrate(bad).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(map->tree().size(), size_before);
  map->Clear();
  EXPECT_EQ(map->tree().size(), 0u);
  EXPECT_EQ(map->Query({0.30, 0.0, 0.06}), VoxelState::kUnknown);
}

TEST(OccupancyMapTest, DiscretizedAndPerPointInsertionHitTheSameVoxels) {
  OccupancyMap::Config exact;
  exact.discretize = false;
  auto fast = MakeMap();
  auto slow = MakeMap(exact);
  const Rendered r = Render({kBoxA, kBoxB}, 160, 120);
  ASSERT_TRUE(fast->Integrate(r.frame).ok());
  ASSERT_TRUE(slow->Integrate(r.frame).ok());
  EXPECT_LT(fast->last_stats().num_rays, slow->last_stats().num_rays / 4);
  const auto a = OccupiedKeys(fast->tree());
  EXPECT_GT(a.size(), 50u);
  EXPECT_EQ(a, OccupiedKeys(slow->tree()));
  EXPECT_EQ(fast->Query({0.40, 0.0, 0.06}), VoxelState::kFree);
  EXPECT_EQ(slow->Query({0.40, 0.0, 0.06}), VoxelState::kFree);
}

// Every leaf (key, depth, log-odds) of a copy of `tree` pruned (identical children merged, as
// octomap's non-lazy updates do), so trees that hold the same voxels compare equal.
std::vector<std::tuple<int, int, int, unsigned, float>> Leaves(const octomap::OcTree& tree) {
  octomap::OcTree pruned(tree);
  pruned.prune();
  std::vector<std::tuple<int, int, int, unsigned, float>> out;
  for (auto it = pruned.begin_leafs(), end = pruned.end_leafs(); it != end; ++it) {
    out.push_back({it.getKey()[0], it.getKey()[1], it.getKey()[2], it.getDepth(), it->getLogOdds()});
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The fast path (key loop, bitmap ray-voxel set, lazy updates) against octomap's own discretized
// insertPointCloud, the slow reference, over frames that fill and then clear: with every return a
// hit (no table rule, no free rays) both must give the same tree, leaf for leaf, log-odds included.
TEST(OccupancyMapTest, IntegrationEqualsOctomapsDiscretizedInsertion) {
  OccupancyMap::Config c;
  c.drop_table_returns = false;
  c.free_rays_beyond_range = false;
  auto map = MakeMap(c);
  octomap::OcTree ref(c.resolution_m);
  ref.setProbHit(c.prob_hit);
  ref.setProbMiss(c.prob_miss);
  ref.setClampingThresMin(c.clamping_thres_min);
  ref.setClampingThresMax(c.clamping_thres_max);
  ref.setOccupancyThres(c.occupancy_thres);
  const Eigen::Vector3f offset = c.map_origin_base_m.cast<float>();
  int frames = 0;
  for (const auto& boxes : {std::vector<SyntheticBox>{kBoxA, kBoxB}, std::vector<SyntheticBox>{kBoxB},
                            std::vector<SyntheticBox>{}, std::vector<SyntheticBox>{kBoxA}}) {
    const Rendered r = Render(boxes, 320, 240);
    ASSERT_TRUE(map->Integrate(r.frame).ok());
    const DepthPoints pts = PointsOf(c, r.frame);
    ASSERT_GT(pts.points_base.size(), 1000u);
    octomap::Pointcloud cloud;
    for (const Eigen::Vector3f& p_base : pts.points_base) {
      const Eigen::Vector3f p = p_base - offset;
      cloud.push_back(p.x(), p.y(), p.z());
    }
    const Eigen::Vector3f o = pts.origin_base.cast<float>() - offset;
    ref.insertPointCloud(cloud, octomap::point3d(o.x(), o.y(), o.z()), -1.0, /*lazy_eval=*/false,
                         /*discretize=*/true);
    const auto got = Leaves(map->tree());
    const auto want = Leaves(ref);
    ASSERT_GT(want.size(), 1000u);
    ASSERT_EQ(got.size(), want.size()) << "frame " << frames;
    EXPECT_TRUE(got == want) << "frame " << frames;
    ++frames;
  }
}

TEST(OccupancyMapTest, FreeRaysClearWhereThereIsNoReturn) {
  // A small table: most pixels see nothing (+inf = beyond range).
  SyntheticScene small;
  small.table_min_xy_m = {0.0, -0.1};
  small.table_max_xy_m = {0.3, 0.1};
  const Rendered r = Render({}, 80, 60, DepthEncoding::kFloat32Metres, &small);
  const Eigen::Vector3d in_empty_view = StandardCamera() * Eigen::Vector3d(0.25, 0.0, 0.6);
  OccupancyMap::Config c;
  c.free_rays_beyond_range = false;
  auto without = MakeMap(c);
  ASSERT_TRUE(without->Integrate(r.frame).ok());
  EXPECT_EQ(without->Query(in_empty_view), VoxelState::kUnknown);
  c.free_rays_beyond_range = true;
  auto with = MakeMap(c);
  ASSERT_TRUE(with->Integrate(r.frame).ok());
  EXPECT_EQ(with->Query(in_empty_view), VoxelState::kFree);
  EXPECT_GT(with->last_stats().num_free_targets, without->last_stats().num_free_targets);
}

TEST(OccupancyMapTest, FinerResolutionWorks) {
  OccupancyMap::Config c;
  c.resolution_m = 0.01;
  auto map = MakeMap(c);
  const Rendered r = Render({kBoxA});
  ASSERT_TRUE(map->Integrate(r.frame).ok());
  EXPECT_EQ(map->tree().getResolution(), 0.01);
  EXPECT_EQ(map->Query({0.303, 0.0, 0.06}), VoxelState::kOccupied);
  EXPECT_EQ(map->Query({0.313, 0.0, 0.06}), VoxelState::kFree);
}

}  // namespace
}  // namespace pathformer
