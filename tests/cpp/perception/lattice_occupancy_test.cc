#include "pathformer/perception/lattice_occupancy.h"

#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include "pathformer/perception/occupancy_map.h"
#include "perception_test_util.h"

namespace pathformer {
namespace {

using test::BoxCells;
using test::DefaultSpec;
using test::StandardCamera;

const SyntheticBox kBoxA{{0.195, -0.045, 0.0}, {0.305, 0.045, 0.125}};
const SyntheticBox kBoxB{{0.195, 0.155, 0.0}, {0.305, 0.245, 0.125}};

std::unique_ptr<LatticeOccupancy> MakeLattice(const LatticeOccupancy::Config& c = {}) {
  std::unique_ptr<LatticeOccupancy> l;
  const Status s = LatticeOccupancy::Create(DefaultSpec(), c, &l);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return l;
}

std::unique_ptr<OccupancyMap> MakeMap(double resolution_m = 0.02, int stride = 1) {
  OccupancyMap::Config c;
  c.resolution_m = resolution_m;
  c.stride = stride;
  std::unique_ptr<OccupancyMap> map;
  EXPECT_TRUE(OccupancyMap::Create(c, &map).ok());
  return map;
}

void IntegrateBoxes(OccupancyMap* map, const std::vector<SyntheticBox>& boxes, int frames) {
  SyntheticScene scene;
  scene.boxes = boxes;
  std::vector<std::uint8_t> buffer;
  DepthFrame frame;
  ASSERT_TRUE(RenderDepth(scene, MakeIntrinsics(640, 480, 60.0 * M_PI / 180.0), StandardCamera(),
                          DepthEncoding::kUint16Millimetres, &buffer, &frame).ok());
  for (int i = 0; i < frames; ++i) ASSERT_TRUE(map->Integrate(frame).ok());
}

int Count(const std::vector<std::uint8_t>& m) {
  int n = 0;
  for (std::uint8_t v : m) n += v ? 1 : 0;
  return n;
}

int CellFlat(int x, int y, int z) { return DefaultSpec().flat({x, y, z}); }

TEST(InflateClearanceTest, FastMatchesReferenceOnRandomGrids) {
  const LatticeSpec spec = DefaultSpec();
  std::mt19937 rng(7);
  std::vector<std::uint8_t> occ(spec.num_cells()), fast(spec.num_cells()), slow(spec.num_cells());
  std::vector<std::uint8_t> scratch;
  const ToolClearance clearances[] = {{1, 5}, {0, 0}, {2, 3}, {1, 40}};
  for (const ToolClearance& cl : clearances) {
    for (double density : {0.0005, 0.01, 0.1, 0.5}) {
      std::bernoulli_distribution bit(density);
      for (auto& v : occ) v = bit(rng) ? 1 : 0;
      InflateClearance(spec, cl, occ.data(), fast.data(), &scratch);
      InflateClearanceReference(spec, cl, occ.data(), slow.data());
      EXPECT_EQ(fast, slow) << "xy=" << cl.xy_cells << " up=" << cl.up_cells << " p=" << density;
    }
  }
}

TEST(InflateClearanceTest, OneObstacleBlocksTheToolRule) {
  // blocked[x,y,z] = any occupied[x+dx, y+dy, z+dz], |dx|,|dy| <= 1, 0 <= dz <= 5.
  const LatticeSpec spec = DefaultSpec();
  std::vector<std::uint8_t> occ(spec.num_cells(), 0), blocked(spec.num_cells());
  std::vector<std::uint8_t> scratch;
  occ[spec.flat({3, -4, 10})] = 1;
  InflateClearance(spec, ToolClearance{}, occ.data(), blocked.data(), &scratch);
  for (int f = 0; f < spec.num_cells(); ++f) {
    const Cell c = spec.unflat(f);
    const bool expect = std::abs(c[0] - 3) <= 1 && std::abs(c[1] + 4) <= 1 && c[2] >= 5 &&
                        c[2] <= 10;
    ASSERT_EQ(blocked[f] != 0, expect) << c[0] << "," << c[1] << "," << c[2];
  }
  EXPECT_EQ(Count(blocked), 9 * 6);
}

TEST(LatticeOccupancyTest, EmptyTreeGivesOmega) {
  auto lattice = MakeLattice();
  auto map = MakeMap();
  ASSERT_TRUE(lattice->Update(*map).ok());
  EXPECT_EQ(Count(lattice->occupied()), 0);
  EXPECT_EQ(Count(lattice->free()), DefaultSpec().num_cells());  // all-ones Omega by default

  const std::string path = "/tmp/pathformer_lattice_test_omega_" + std::to_string(::getpid());
  const std::vector<std::uint8_t> omega = test::LoadPythonOmega(path);
  std::remove(path.c_str());
  if (omega.empty()) GTEST_SKIP() << "Python Omega not available (PATHFORMER_PYTHON)";
  ASSERT_EQ(omega.size(), static_cast<std::size_t>(DefaultSpec().num_cells()));
  ASSERT_TRUE(lattice->SetOmega(omega).ok());
  EXPECT_EQ(lattice->free(), omega);  // Python writes 0/1 bytes
  EXPECT_GT(Count(omega), 1000);
  ASSERT_TRUE(lattice->Update(*map).ok());
  EXPECT_EQ(lattice->free(), omega);
}

TEST(LatticeOccupancyTest, BoxCellsBecomeOccupiedAndTheSpaceInFrontStaysFree) {
  const std::pair<double, int> variants[] = {{0.02, 1}, {0.01, 1}, {0.02, 2}};
  for (const auto& [resolution, stride] : variants) {
    SCOPED_TRACE("resolution " + std::to_string(resolution) + " stride " + std::to_string(stride));
    auto lattice = MakeLattice();
    auto map = MakeMap(resolution, stride);
    IntegrateBoxes(map.get(), {kBoxA}, 3);
    ASSERT_TRUE(lattice->Update(*map).ok());
    const std::vector<std::uint8_t> truth = BoxCells(DefaultSpec(), kBoxA);
    ASSERT_EQ(Count(truth), 6 * 5 * 7);  // x 10..15, y -2..2, z 0..6
    const auto& occ = lattice->occupied();
    int covered = 0;
    for (int f = 0; f < DefaultSpec().num_cells(); ++f) {
      const Cell c = DefaultSpec().unflat(f);
      // No false positives (exact depth), in particular not the table's z = 0 layer.
      ASSERT_TRUE(!occ[f] || truth[f]) << c[0] << "," << c[1] << "," << c[2];
      covered += (occ[f] && truth[f]) ? 1 : 0;
      // Every box cell is kept away from the tool.
      if (truth[f]) {
        EXPECT_FALSE(lattice->free()[f]) << c[0] << "," << c[1] << "," << c[2];
      }
    }
    // The visible faces plus the filled inside; a few hidden side cells may be seen through.
    EXPECT_GE(covered, static_cast<int>(0.9 * Count(truth)));
    // The front face (x = 15) including its bottom layer, and the top layer.
    for (int y = -2; y <= 2; ++y) {
      for (int z = 0; z <= 6; ++z) EXPECT_TRUE(occ[CellFlat(15, y, z)]) << y << "," << z;
      for (int x = 10; x <= 15; ++x) EXPECT_TRUE(occ[CellFlat(x, y, 6)]) << x << "," << y;
    }
    // In front of the box (beyond the 1-cell clearance) and above it: free.
    for (int y = -2; y <= 2; ++y) {
      for (int x = 17; x <= 20; ++x) {
        for (int z = 0; z <= 6; ++z) {
          EXPECT_TRUE(lattice->free()[CellFlat(x, y, z)]) << x << "," << y << "," << z;
          EXPECT_TRUE(lattice->observed()[CellFlat(x, y, z)]) << x << "," << y << "," << z;
        }
      }
      for (int x = 10; x <= 15; ++x) EXPECT_TRUE(lattice->free()[CellFlat(x, y, 7)]);
    }
    // Below and beside-below of the box: blocked by the tool rule (up to 5 cells above).
    EXPECT_FALSE(lattice->free()[CellFlat(16, 0, 3)]);
    EXPECT_FALSE(lattice->free()[CellFlat(9, 3, 1)]);
    EXPECT_TRUE(lattice->free()[CellFlat(18, 0, 3)]);
  }
}

TEST(LatticeOccupancyTest, ColumnFillCoversTheHiddenInside) {
  using Fill = LatticeOccupancy::ColumnFill;
  std::unique_ptr<LatticeOccupancy> lattices[3];
  const Fill fills[3] = {Fill::kNone, Fill::kBelowUnobserved, Fill::kBelowOccupied};
  for (int i = 0; i < 3; ++i) {
    LatticeOccupancy::Config c;
    c.column_fill = fills[i];
    lattices[i] = MakeLattice(c);
  }
  auto map = MakeMap();
  IntegrateBoxes(map.get(), {kBoxA}, 1);
  for (auto& l : lattices) ASSERT_TRUE(l->Update(*map).ok());
  EXPECT_FALSE(lattices[0]->occupied()[CellFlat(12, 0, 3)]);  // never seen
  EXPECT_FALSE(lattices[0]->observed()[CellFlat(12, 0, 3)]);
  EXPECT_TRUE(lattices[1]->occupied()[CellFlat(12, 0, 3)]);
  EXPECT_TRUE(lattices[2]->occupied()[CellFlat(12, 0, 3)]);
  const int n0 = Count(lattices[0]->occupied()), n1 = Count(lattices[1]->occupied()),
            n2 = Count(lattices[2]->occupied());
  EXPECT_LT(n0, n1);
  EXPECT_LE(n1, n2);
  // Filling only adds cells, and only below occupied ones.
  for (int f = 0; f < DefaultSpec().num_cells(); ++f) {
    ASSERT_TRUE(!lattices[0]->occupied()[f] || lattices[1]->occupied()[f]);
    ASSERT_TRUE(!lattices[1]->occupied()[f] || lattices[2]->occupied()[f]);
  }
}

TEST(LatticeOccupancyTest, ContainerInsideStaysFree) {
  // Walls 1 cm thick, 10.5 cm high, floor 8 mm (its top inside cell z = 0), seen from the
  // standard camera.
  const double x0 = 0.165, x1 = 0.295, y0 = -0.065, y1 = 0.065, h = 0.105, w = 0.01;
  const std::vector<SyntheticBox> container = {
      {{x0, y0, 0.0}, {x1, y1, 0.008}},       // floor
      {{x0, y0, 0.0}, {x0 + w, y1, h}},       // back wall
      {{x1 - w, y0, 0.0}, {x1, y1, h}},       // front wall
      {{x0, y0, 0.0}, {x1, y0 + w, h}},       // side walls
      {{x0, y1 - w, 0.0}, {x1, y1, h}}};
  auto lattice = MakeLattice();
  auto map = MakeMap();
  IntegrateBoxes(map.get(), container, 2);
  ASSERT_TRUE(lattice->Update(*map).ok());
  // The middle of the inside, one cell above the floor: not occupied (seen from above).
  for (int z = 1; z <= 5; ++z) EXPECT_FALSE(lattice->occupied()[CellFlat(11, 0, z)]) << z;
  EXPECT_TRUE(lattice->free()[CellFlat(11, 0, 3)]);
  EXPECT_TRUE(lattice->occupied()[CellFlat(10, 0, 0)]);    // floor (its front part is hidden)
  EXPECT_TRUE(lattice->occupied()[CellFlat(14, 0, 4)]);    // front wall
}

TEST(LatticeOccupancyTest, MovedBoxLeavesItsOldCellsFree) {
  auto lattice = MakeLattice();
  auto map = MakeMap();
  IntegrateBoxes(map.get(), {kBoxA}, 8);
  ASSERT_TRUE(lattice->Update(*map).ok());
  const std::vector<std::uint8_t> truth_a = BoxCells(DefaultSpec(), kBoxA);
  const std::vector<std::uint8_t> truth_b = BoxCells(DefaultSpec(), kBoxB);
  EXPECT_TRUE(lattice->occupied()[CellFlat(15, 0, 3)]);

  IntegrateBoxes(map.get(), {kBoxB}, 8);
  ASSERT_TRUE(lattice->Update(*map).ok());
  int b_covered = 0;
  for (int f = 0; f < DefaultSpec().num_cells(); ++f) {
    if (truth_a[f]) {
      const Cell c = DefaultSpec().unflat(f);
      EXPECT_FALSE(lattice->occupied()[f]) << c[0] << "," << c[1] << "," << c[2];
      EXPECT_TRUE(lattice->free()[f]) << c[0] << "," << c[1] << "," << c[2];
    }
    b_covered += (truth_b[f] && lattice->occupied()[f]) ? 1 : 0;
    EXPECT_TRUE(!lattice->occupied()[f] || truth_b[f]);
  }
  EXPECT_GE(b_covered, static_cast<int>(0.9 * Count(truth_b)));
}

TEST(LatticeOccupancyTest, RejectsBadInputs) {
  auto lattice = MakeLattice();
  EXPECT_EQ(lattice->SetOmega(std::vector<std::uint8_t>(10, 1)).code(),
            StatusCode::kInvalidArgument);
  auto map = MakeMap();
  Eigen::Isometry3d rotated = map->T_base_map();
  rotated.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_FALSE(lattice->Update(map->tree(), rotated).ok());
  std::unique_ptr<LatticeOccupancy> l;
  LatticeOccupancy::Config c;
  c.clearance.up_cells = -1;
  EXPECT_FALSE(LatticeOccupancy::Create(DefaultSpec(), c, &l).ok());
  EXPECT_FALSE(LatticeOccupancy::Create(LatticeSpec{}, {}, &l).ok());
}

}  // namespace
}  // namespace pathformer
