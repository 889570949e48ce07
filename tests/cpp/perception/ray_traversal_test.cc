// RayTraversal against octomap's own computeRayKeys (the reference): the same keys, in the same
// order, on random rays of a camera-sized scene, on rays along and across voxel boundaries, and
// the same refusal outside the tree's key range.
#include "pathformer/perception/ray_traversal.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

namespace pathformer {
namespace {

std::vector<octomap::OcTreeKey> Traversed(const RayTraversal& rays, const octomap::point3d& a,
                                          const octomap::point3d& b, bool* ok) {
  std::vector<octomap::OcTreeKey> keys;
  *ok = rays.Traverse(a, b, [&keys](const octomap::OcTreeKey& k) { keys.push_back(k); });
  return keys;
}

std::vector<octomap::OcTreeKey> Reference(const octomap::OcTree& tree, const octomap::point3d& a,
                                          const octomap::point3d& b, bool* ok) {
  octomap::KeyRay ray;
  *ok = tree.computeRayKeys(a, b, ray);
  return std::vector<octomap::OcTreeKey>(ray.begin(), ray.end());
}

void ExpectSameRays(double resolution_m, const std::vector<std::pair<octomap::point3d, octomap::point3d>>& rays_m) {
  const octomap::OcTree tree(resolution_m);
  const RayTraversal rays(tree.getResolution());
  std::size_t voxels = 0;
  for (const auto& [a, b] : rays_m) {
    bool ok = false, ok_ref = false;
    const auto got = Traversed(rays, a, b, &ok);
    const auto want = Reference(tree, a, b, &ok_ref);
    ASSERT_EQ(ok, ok_ref) << a << " -> " << b;
    ASSERT_EQ(got.size(), want.size()) << a << " -> " << b;
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_TRUE(got[i] == want[i]) << a << " -> " << b << " voxel " << i;
    voxels += got.size();
  }
  EXPECT_GT(voxels, rays_m.size());  // the rays were long enough to cross voxels
}

TEST(RayTraversalTest, RandomCameraRaysMatchComputeRayKeys) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> end_xy(-0.5f, 0.5f), end_z(-0.02f, 0.4f);
  std::uniform_real_distribution<float> cam(-0.1f, 0.1f);
  std::vector<std::pair<octomap::point3d, octomap::point3d>> rays_m;
  for (int i = 0; i < 20000; ++i) {
    const octomap::point3d origin(0.75f + cam(rng), cam(rng), 0.65f + cam(rng));
    rays_m.emplace_back(origin, octomap::point3d(end_xy(rng), end_xy(rng), end_z(rng)));
  }
  ExpectSameRays(0.02, rays_m);
  ExpectSameRays(0.01, rays_m);
}

TEST(RayTraversalTest, AxisAlignedBoundaryAndShortRaysMatchComputeRayKeys) {
  std::vector<std::pair<octomap::point3d, octomap::point3d>> rays_m;
  // Along each axis and diagonals, starting and ending on voxel boundaries and centres.
  for (float s : {0.0f, 0.01f, 0.02f, -0.02f, 0.03f}) {
    rays_m.emplace_back(octomap::point3d(s, 0.f, 0.f), octomap::point3d(s + 0.4f, 0.f, 0.f));
    rays_m.emplace_back(octomap::point3d(0.f, s, 0.f), octomap::point3d(0.f, s - 0.4f, 0.f));
    rays_m.emplace_back(octomap::point3d(0.f, 0.f, s), octomap::point3d(0.f, 0.f, s + 0.3f));
    rays_m.emplace_back(octomap::point3d(s, s, s), octomap::point3d(s + 0.2f, s + 0.2f, s + 0.2f));
    rays_m.emplace_back(octomap::point3d(s, -s, s), octomap::point3d(s - 0.2f, s + 0.2f, s));
  }
  // Inside one voxel (nothing visited) and into the neighbour.
  rays_m.emplace_back(octomap::point3d(0.001f, 0.001f, 0.001f), octomap::point3d(0.015f, 0.012f, 0.003f));
  rays_m.emplace_back(octomap::point3d(0.019f, 0.001f, 0.001f), octomap::point3d(0.021f, 0.001f, 0.001f));
  ExpectSameRays(0.02, rays_m);
}

TEST(RayTraversalTest, OutsideTheKeyRangeIsRefusedLikeOctomap) {
  const octomap::OcTree tree(0.02);
  const RayTraversal rays(tree.getResolution());
  const octomap::point3d inside(0.1f, 0.1f, 0.1f), outside(700.0f, 0.0f, 0.0f);
  for (const auto& [a, b] : {std::pair{inside, outside}, std::pair{outside, inside}}) {
    bool ok = true, ok_ref = true;
    EXPECT_TRUE(Traversed(rays, a, b, &ok).empty());
    Reference(tree, a, b, &ok_ref);
    EXPECT_FALSE(ok);
    EXPECT_EQ(ok, ok_ref);
  }
  octomap::OcTreeKey key;
  EXPECT_FALSE(rays.CoordToKey(octomap::point3d(std::nanf(""), 0.f, 0.f), &key));
  ASSERT_TRUE(rays.CoordToKey(octomap::point3d(-0.001f, 0.0f, 0.039f), &key));
  EXPECT_TRUE(key == tree.coordToKey(octomap::point3d(-0.001f, 0.0f, 0.039f)));
}

}  // namespace
}  // namespace pathformer
