#include "pathformer/perception/object_fit.h"

#include <cmath>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

constexpr double kCell = 0.005;

// Cells of the 5 mm grid whose centre lies inside a shape: inside(x, y) -> height (0 = outside).
template <typename F>
std::vector<GridCell> Raster(F inside) {
  std::vector<GridCell> cells;
  for (int i = -60; i < 60; ++i) {
    for (int j = -60; j < 60; ++j) {
      const float x = 0.2f + (i + 0.5f) * kCell, y = -0.1f + (j + 0.5f) * kCell;
      const double h = inside(x - 0.2, y + 0.1);
      if (h <= 0) continue;
      GridCell c;
      c.x_m = x;
      c.y_m = y;
      c.max_height_m = static_cast<float>(h);
      c.num_points = 4;
      c.num_colored = 4;
      c.rgb_sum[0] = 4 * 30.f;
      c.rgb_sum[1] = 4 * 60.f;
      c.rgb_sum[2] = 4 * 200.f;
      cells.push_back(c);
    }
  }
  return cells;
}

TEST(ObjectFit, ATurnedBoxGivesItsCentreSizeAndYaw) {
  const double yaw = 0.5, lx = 0.15, ly = 0.07, h = 0.03;
  const auto cells = Raster([&](double x, double y) {
    const double a = std::cos(yaw) * x + std::sin(yaw) * y, b = -std::sin(yaw) * x + std::cos(yaw) * y;
    return (std::abs(a) <= lx / 2 && std::abs(b) <= ly / 2) ? h : 0.0;
  });
  ObjectFitter fitter;
  ObjectGeometry g;
  ASSERT_TRUE(fitter.Fit(cells.data(), static_cast<int>(cells.size()), kCell, TablePlane(), &g).ok());
  EXPECT_EQ(g.shape, ObjectShape::kBox);
  EXPECT_NEAR(g.centre_base_m.x(), 0.2, 0.004);
  EXPECT_NEAR(g.centre_base_m.y(), -0.1, 0.004);
  EXPECT_NEAR(g.centre_base_m.z(), h / 2, 1e-6);
  EXPECT_NEAR(g.size_m.x(), lx, 0.008);
  EXPECT_NEAR(g.size_m.y(), ly, 0.008);
  EXPECT_NEAR(g.size_m.z(), h, 1e-6);
  EXPECT_NEAR(g.yaw_rad, yaw, 0.05);
  ASSERT_TRUE(g.has_color);
  EXPECT_NEAR(g.mean_rgb[2], 200.f, 1e-3);
}

TEST(ObjectFit, ADiscIsACylinderAndALowInsideIsAContainer) {
  const auto disc = Raster([](double x, double y) { return std::hypot(x, y) <= 0.04 ? 0.1 : 0.0; });
  ObjectFitter fitter;
  ObjectGeometry g;
  ASSERT_TRUE(fitter.Fit(disc.data(), static_cast<int>(disc.size()), kCell, TablePlane(), &g).ok());
  EXPECT_EQ(g.shape, ObjectShape::kCylinder) << "corners " << g.corner_fill << " fill " << g.fill_fraction
                                             << " size " << g.size_m.transpose() << " yaw " << g.yaw_rad;
  EXPECT_NEAR(g.size_m.x(), 0.08, 0.008);
  EXPECT_EQ(g.yaw_rad, 0.0);
  const auto bin = Raster([](double x, double y) {
    if (std::abs(x) > 0.11 || std::abs(y) > 0.09) return 0.0;
    return (std::abs(x) > 0.1 || std::abs(y) > 0.08) ? 0.09 : 0.01;  // walls and floor
  });
  ASSERT_TRUE(fitter.Fit(bin.data(), static_cast<int>(bin.size()), kCell, TablePlane(), &g).ok());
  EXPECT_EQ(g.shape, ObjectShape::kContainer);
  EXPECT_NEAR(g.size_m.z(), 0.09, 1e-6);
  EXPECT_NEAR(g.size_m.x(), 0.22, 0.008);
}

TEST(ObjectFit, StandsOnATiltedOrRaisedPlaneAndRefusesTooFewCells) {
  const auto cells = Raster([](double x, double y) { return (std::abs(x) <= 0.02 && std::abs(y) <= 0.02) ? 0.04 : 0.0; });
  TablePlane raised;
  raised.offset_m = -0.01;  // the table at z = 0.01
  ObjectFitter fitter;
  ObjectGeometry g;
  ASSERT_TRUE(fitter.Fit(cells.data(), static_cast<int>(cells.size()), kCell, raised, &g).ok());
  EXPECT_NEAR(g.centre_base_m.z(), 0.01 + 0.02, 1e-6);
  EXPECT_FALSE(fitter.Fit(cells.data(), 2, kCell, raised, &g).ok());
  EXPECT_FALSE(fitter.Fit(nullptr, 10, kCell, raised, &g).ok());
}

}  // namespace
}  // namespace pathformer
