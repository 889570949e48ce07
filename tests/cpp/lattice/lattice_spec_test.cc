#include "pathformer/lattice/lattice_spec.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace pathformer {
namespace {

const char* kPaperSpec =
    R"({"resolution_m": 0.02, "x_min": -22, "x_max": 22, "y_min": -22, "y_max": 22,
        "z_min": 0, "z_max": 34, "moves": [[0,0,1],[1,0,0],[-1,0,0],[0,1,0],[0,-1,0],[0,0,-1]]})";

TEST(LatticeSpec, ParsesThePaperLattice) {
  LatticeSpec s;
  std::string err;
  ASSERT_TRUE(ParseLatticeSpec(kPaperSpec, &s, &err)) << err;
  EXPECT_EQ(s.sx(), 45);
  EXPECT_EQ(s.sy(), 45);
  EXPECT_EQ(s.sz(), 35);
  EXPECT_EQ(s.num_cells(), 70875);
}

// The compiled-in lattice is the one in python_train/pathformer/lattice.json (the Python side's
// package data), moves included: ParseLatticeSpec refuses another move vocabulary.
TEST(LatticeSpec, DefaultIsTheSharedLatticeJson) {
  std::ifstream f(std::string(PATHFORMER_SOURCE_DIR) + "/python_train/pathformer/lattice.json");
  ASSERT_TRUE(f.good());
  std::stringstream text;
  text << f.rdbuf();
  LatticeSpec s;
  std::string err;
  ASSERT_TRUE(ParseLatticeSpec(text.str(), &s, &err)) << err;
  EXPECT_TRUE(s == DefaultLatticeSpec());
  EXPECT_EQ(DefaultLatticeSpec().num_cells(), 70875);
}

TEST(LatticeSpec, FlatIndexRoundTripsAndMatchesPythonOrder) {
  LatticeSpec s;
  std::string err;
  ASSERT_TRUE(ParseLatticeSpec(kPaperSpec, &s, &err));
  EXPECT_EQ(s.flat({-22, -22, 0}), 0);
  EXPECT_EQ(s.flat({-22, -22, 1}), 1);         // z fastest
  EXPECT_EQ(s.flat({-22, -21, 0}), 35);        // then y
  EXPECT_EQ(s.flat({-21, -22, 0}), 45 * 35);   // x slowest
  for (int f : {0, 1, 1234, 70874}) EXPECT_EQ(s.flat(s.unflat(f)), f);
  EXPECT_TRUE(s.in_bounds({22, -22, 34}));
  EXPECT_FALSE(s.in_bounds({23, 0, 0}));
  EXPECT_FALSE(s.in_bounds({0, 0, -1}));
}

TEST(LatticeSpec, RejectsMalformedSpecs) {
  LatticeSpec s;
  std::string err;
  EXPECT_FALSE(ParseLatticeSpec("not json", &s, &err));
  EXPECT_FALSE(ParseLatticeSpec(R"({"resolution_m": 0.02})", &s, &err));
  EXPECT_NE(err.find("x_min"), std::string::npos);
  EXPECT_FALSE(ParseLatticeSpec(
      R"({"resolution_m": -1, "x_min": 0, "x_max": 1, "y_min": 0, "y_max": 1, "z_min": 0, "z_max": 1})",
      &s, &err));
  EXPECT_FALSE(ParseLatticeSpec(
      R"({"resolution_m": 0.02, "x_min": 5, "x_max": 1, "y_min": 0, "y_max": 1, "z_min": 0, "z_max": 1})",
      &s, &err));
  EXPECT_FALSE(ParseLatticeSpec(
      R"({"resolution_m": 0.02, "x_min": 0, "x_max": 1, "y_min": 0, "y_max": 1, "z_min": 0, "z_max": 1,
          "moves": [[1,0,0],[0,0,1],[-1,0,0],[0,1,0],[0,-1,0],[0,0,-1]]})",
      &s, &err));
  EXPECT_NE(err.find("move"), std::string::npos);
  // Found by fuzzing the model metadata: huge bounds overflowed the extent / cell-count arithmetic.
  EXPECT_FALSE(ParseLatticeSpec(
      R"({"resolution_m": 0.02, "x_min": -22, "x_max": 22, "y_min": 0, "y_max": 450129897, "z_min": 0, "z_max": 44})",
      &s, &err));
  EXPECT_NE(err.find("y_max"), std::string::npos);
  EXPECT_FALSE(ParseLatticeSpec(
      R"({"resolution_m": 0.02, "x_min": -2147483648, "x_max": 2147483647, "y_min": 0, "y_max": 1, "z_min": 0, "z_max": 1})",
      &s, &err));
  EXPECT_FALSE(ParseLatticeSpec(
      R"({"resolution_m": 0.02, "x_min": 0, "x_max": 18446744073709551615, "y_min": 0, "y_max": 1, "z_min": 0, "z_max": 1})",
      &s, &err));
  EXPECT_FALSE(ParseLatticeSpec(
      R"({"resolution_m": 0.02, "x_min": -60000, "x_max": 60000, "y_min": -60000, "y_max": 60000, "z_min": 0, "z_max": 60000})",
      &s, &err));
  EXPECT_NE(err.find("oversized"), std::string::npos);
}

TEST(LatticeSpecTest, CellTextNamesTheCell) {
  EXPECT_EQ(CellText({3, -12, 0}), "(3, -12, 0)");
}

}  // namespace
}  // namespace pathformer
