#include "pathformer/kinematics/workspace_mask.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "pathformer/kinematics/ik_solver.h"

namespace pathformer {
namespace {

std::string TempPath(const std::string& name) {
  return testing::TempDir() + "/pathformer_workspace_" + name;
}

// The Python side's spec and Omega (python -m pathformer.workspace). Returns false if there is
// no Python to ask.
bool PythonOmega(LatticeSpec* spec, WorkspaceMask* omega, std::string* error) {
  const std::string python = PATHFORMER_PYTHON;
  if (python.empty()) {
    *error = "PATHFORMER_PYTHON not configured";
    return false;
  }
  const std::string omega_path = TempPath("omega.bin");
  const std::string spec_path = TempPath("spec.json");
  const std::string cmd = "cd '" PATHFORMER_SOURCE_DIR "/python_train' && '" + python +
                          "' -m pathformer.workspace --dump-omega '" + omega_path +
                          "' --dump-spec '" + spec_path + "' > /dev/null";
  if (std::system(cmd.c_str()) != 0) {
    *error = "command failed: " + cmd;
    return false;
  }
  std::ifstream in(spec_path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.contains("lattice") ||
      !ParseLatticeSpec(j["lattice"].dump(), spec, error)) {
    if (error->empty()) *error = "bad spec dump";
    return false;
  }
  const Status s = WorkspaceMask::LoadRaw(omega_path, *spec, omega);
  if (!s.ok()) *error = s.ToString();
  return s.ok();
}

RobotModel LoadLite6() {
  RobotModel m;
  const Status s = RobotModel::Load(PATHFORMER_DEFAULT_URDF, &m);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return m;
}

TEST(WorkspaceMask, MatchesPythonOmegaCellForCell) {
  LatticeSpec spec;
  WorkspaceMask py;
  std::string error;
  if (!PythonOmega(&spec, &py, &error)) GTEST_SKIP() << error;
  const RobotModel model = LoadLite6();
  WorkspaceMask cc;
  const auto t0 = std::chrono::steady_clock::now();
  const Status s = WorkspaceMask::Compute(model, spec, WorkspaceMask::Config(), &cc);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(s.ok()) << s.ToString();
  int only_cc = 0, only_py = 0;
  IkSolver::Config ik_cfg;
  ik_cfg.pos_tol_m = 5e-4;
  ik_cfg.angle_tol_rad = 0.5 * M_PI / 180.0;
  ik_cfg.restarts = 64;
  IkSolver probe(model, ik_cfg);
  for (int f = 0; f < spec.num_cells(); ++f) {
    if (cc.flat()[f] == py.flat()[f]) continue;
    (cc.flat()[f] ? only_cc : only_py) += 1;
    if (only_cc + only_py <= 20) {
      const Cell c = spec.unflat(f);
      const Eigen::Vector3d p(spec.resolution_m * c[0], spec.resolution_m * c[1],
                              spec.resolution_m * c[2]);
      RobotModel::JointVector q;
      IkSolver::Report rep;
      const Status ps = probe.SolveToolDown(p, RobotModel::JointVector::Zero(), &q, &rep);
      std::printf("  differs: cell (%d, %d, %d) r_xy %.4f in %s only; 64-restart IkSolver: %s "
                  "(%.3f mm, %.3f deg)\n",
                  c[0], c[1], c[2], std::hypot(p.x(), p.y()), cc.flat()[f] ? "C++" : "Python",
                  ps.ok() ? "reached" : "not reached", rep.pos_err_m * 1e3,
                  rep.angle_err_rad * 180.0 / M_PI);
    }
  }
  std::printf("Omega: C++ %d cells, Python %d cells, %d differ (%d only C++, %d only Python); "
              "C++ computed in %.2f s\n",
              cc.count(), py.count(), only_cc + only_py, only_cc, only_py, seconds);
  EXPECT_EQ(only_cc + only_py, 0);
}

TEST(WorkspaceMask, RuleBasics) {
  const RobotModel model = LoadLite6();
  // A small lattice around the keep-out cylinder and beyond the reach.
  LatticeSpec spec;
  spec.resolution_m = 0.02;
  spec.x_min = 0;
  spec.x_max = 40;
  spec.y_min = 0;
  spec.y_max = 0;
  spec.z_min = 5;
  spec.z_max = 5;
  WorkspaceMask m;
  ASSERT_TRUE(WorkspaceMask::Compute(model, spec, WorkspaceMask::Config(), &m).ok());
  for (int x = 0; x < 6; ++x) EXPECT_FALSE(m.Contains({x, 0, 5})) << x;  // r_xy < 0.12 m
  EXPECT_TRUE(m.Contains({6, 0, 5}));    // 0.12 m: on the keep-out boundary, kept
  EXPECT_TRUE(m.Contains({15, 0, 5}));   // 0.30 m, 0.1 m up
  EXPECT_FALSE(m.Contains({40, 0, 5}));  // 0.80 m: out of reach
  EXPECT_FALSE(m.Contains({41, 0, 5}));  // outside the lattice
  // A cell's verdict does not depend on the lattice around it: a lattice of one cell agrees.
  for (int x : {6, 15, 25, 30}) {
    LatticeSpec one = spec;
    one.x_min = one.x_max = x;
    WorkspaceMask m1;
    ASSERT_TRUE(WorkspaceMask::Compute(model, one, WorkspaceMask::Config(), &m1).ok());
    EXPECT_EQ(m1.Contains({x, 0, 5}), m.Contains({x, 0, 5})) << x;
  }
}

TEST(WorkspaceMask, BoundaryCellsFollowTheReferenceIteration) {
  // Two neighbours on the outer reach boundary, neither reachable exactly inside the 1 deg
  // margin: the reference iteration ends 0.34 mm from (-22, -3, 6), so that cell is in Omega,
  // and 0.5+ mm from (-22, -3, 5), so that one is not, although IkSolver gets within 0.44 mm.
  const RobotModel model = LoadLite6();
  const WorkspaceMask::Config config;
  RobotModel::JointVector q;
  ASSERT_TRUE(WorkspaceMask::Reachable(model, {-0.44, -0.06, 0.12}, config, &q));
  Eigen::Isometry3d T;
  ASSERT_TRUE(model.Forward(q, &T).ok());
  const double err = (T.translation() - Eigen::Vector3d(-0.44, -0.06, 0.12)).norm();
  EXPECT_GT(err, 1e-4);
  EXPECT_LT(err, config.pos_tol_m);
  EXPECT_TRUE(model.WithinLimits(q, config.limit_margin_rad - 1e-12));
  EXPECT_FALSE(WorkspaceMask::Reachable(model, {-0.44, -0.06, 0.10}, config));
  IkSolver ik(model);
  IkSolver::Report rep;
  const RobotModel::JointVector zero = RobotModel::JointVector::Zero();
  EXPECT_TRUE(ik.SolveToolDown({-0.44, -0.06, 0.10}, zero, &q, &rep).ok());
  EXPECT_FALSE(rep.met_targets);
}

TEST(WorkspaceMask, RawMaskValidation) {
  LatticeSpec spec;
  spec.resolution_m = 0.02;
  spec.x_min = spec.y_min = spec.z_min = 0;
  spec.x_max = spec.y_max = spec.z_max = 1;  // 8 cells
  WorkspaceMask m;
  EXPECT_EQ(WorkspaceMask::FromBytes(spec, std::vector<uint8_t>(7, 0), &m).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(WorkspaceMask::FromBytes(spec, std::vector<uint8_t>(8, 2), &m).code(),
            StatusCode::kInvalidArgument);
  std::vector<uint8_t> bytes(8, 0);
  bytes[spec.flat({1, 0, 1})] = 1;
  ASSERT_TRUE(WorkspaceMask::FromBytes(spec, bytes, &m).ok());
  EXPECT_EQ(m.count(), 1);
  EXPECT_TRUE(m.Contains({1, 0, 1}));
  EXPECT_FALSE(m.Contains({1, 1, 1}));
  EXPECT_EQ(WorkspaceMask::LoadRaw(TempPath("missing.bin"), spec, &m).code(),
            StatusCode::kNotFound);
}

}  // namespace
}  // namespace pathformer
