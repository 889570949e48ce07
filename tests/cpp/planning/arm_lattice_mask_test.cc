#include "pathformer/planning/arm_lattice_mask.h"

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "pathformer/kinematics/workspace_mask.h"
#include "pathformer/perception/lattice_occupancy.h"
#include "pathformer/planning/astar.h"
#include "pathformer/planning/motion_planner.h"
#include "pathformer/trajectory/trajectory_timer.h"

namespace pathformer {
namespace {

// The robot, Omega and one prepared mask, built once (the IK sweep over Omega is the slow part).
struct World {
  static World& Get() {
    static World* w = new World();
    return *w;
  }
  bool ok = false;
  std::string error;
  LatticeSpec spec = DefaultLatticeSpec();
  RobotModel model;
  std::unique_ptr<IkSolver> ik;
  std::unique_ptr<CollisionChecker> checker;
  std::vector<uint8_t> omega;
  std::unique_ptr<ArmLatticeMask> mask;
  Vector6d q_home = Vector6d::Zero();

 private:
  World() { Init(); }
  void Init() {
    Status s = RobotModel::Load(PATHFORMER_DEFAULT_URDF, &model);
    if (!s.ok()) return Fail(s.ToString());
    ik = std::make_unique<IkSolver>(model);
    if (!(s = CollisionChecker::Create(CollisionChecker::Config(), &checker)).ok()) return Fail(s.ToString());
    const std::string python = PATHFORMER_PYTHON;
    const std::string path = testing::TempDir() + "/pathformer_arm_mask_omega.bin";
    WorkspaceMask ws;
    const std::string cmd = "cd '" PATHFORMER_SOURCE_DIR "/python_train' && '" + python +
                            "' -m pathformer.workspace --dump-omega '" + path + "' > /dev/null";
    if (!python.empty() && std::system(cmd.c_str()) == 0 && WorkspaceMask::LoadRaw(path, spec, &ws).ok()) {
      omega = ws.flat();
    } else if ((s = WorkspaceMask::Compute(model, spec, WorkspaceMask::Config(), &ws)).ok()) {
      omega = ws.flat();
    } else {
      return Fail(s.ToString());
    }
    if (!ik->SolveToolDown({0.2, 0.0, 0.2}, Vector6d::Zero(), &q_home).ok()) return Fail("no home IK");
    ArmLatticeMask::Config mc;
    mc.q_root = q_home;
    if (!(s = ArmLatticeMask::Create(spec, ik.get(), checker.get(), mc, &mask)).ok()) return Fail(s.ToString());
    if (!(s = mask->Prepare(omega)).ok()) return Fail(s.ToString());
    ok = true;
  }
  void Fail(const std::string& e) { error = e; }
};

struct Box {
  Eigen::Vector3d centre_m, size_m;
};

// Octree of solid boxes (1 cm voxels), the free mask LatticeOccupancy gives for it (Omega, the
// TCP's clearance), and the checker's environment.
void SetScene(const std::vector<Box>& boxes, std::vector<uint8_t>* free) {
  World& w = World::Get();
  const Eigen::Vector3d origin(-0.01, -0.01, -0.01);
  auto tree = std::make_shared<octomap::OcTree>(0.01);
  for (const Box& b : boxes) {
    const Eigen::Vector3d lo = b.centre_m - b.size_m / 2, hi = b.centre_m + b.size_m / 2;
    for (double x = lo.x() + 0.005; x < hi.x(); x += 0.01)
      for (double y = lo.y() + 0.005; y < hi.y(); y += 0.01)
        for (double z = lo.z() + 0.005; z < hi.z(); z += 0.01)
          tree->updateNode(octomap::point3d(x - origin.x(), y - origin.y(), z - origin.z()), true);
  }
  tree->updateInnerOccupancy();
  std::unique_ptr<LatticeOccupancy> occ;
  ASSERT_TRUE(LatticeOccupancy::Create(w.spec, LatticeOccupancy::Config(), &occ).ok());
  ASSERT_TRUE(occ->SetOmega(w.omega).ok());
  Eigen::Isometry3d T_base_map = Eigen::Isometry3d::Identity();
  T_base_map.translation() = origin;
  ASSERT_TRUE(occ->Update(*tree, T_base_map).ok());
  *free = occ->free();
  ASSERT_TRUE(w.checker->SetEnvironment(boxes.empty() ? nullptr : tree, T_base_map).ok());
}

// Tall and low boxes on the table, in the arm's reach, away from the base.
std::vector<Box> RandomBoxes(std::mt19937* rng) {
  std::uniform_real_distribution<double> r(0.18, 0.38), a(-2.2, 2.2), side(0.03, 0.08), h(0.04, 0.30);
  std::uniform_int_distribution<int> n(3, 6);
  std::vector<Box> boxes;
  for (int i = n(*rng); i > 0; --i) {
    const double rr = r(*rng), aa = a(*rng), height = h(*rng);
    boxes.push_back({{rr * std::cos(aa), rr * std::sin(aa), height / 2}, {side(*rng), side(*rng), height}});
  }
  return boxes;
}

// The slow reference: every free cell, its configuration checked by the full InCollision.
std::vector<uint8_t> Reference(const std::vector<uint8_t>& free, int* colliding) {
  World& w = World::Get();
  std::vector<uint8_t> ref = free;
  *colliding = 0;
  for (int f = 0; f < w.spec.num_cells(); ++f) {
    if (free[f] == 0) continue;
    Vector6d q;
    if (!w.mask->CellConfiguration(w.spec.unflat(f), &q)) continue;
    if (w.checker->InCollision(q)) {
      ref[f] = 0;
      ++*colliding;
    }
  }
  return ref;
}

TEST(ArmLatticeMask, NoCellTheFullCheckRejectsIsLeftLegalOnRandomMaps) {
  World& w = World::Get();
  ASSERT_TRUE(w.ok) << w.error;
  std::printf("solved cells: %d\n", w.mask->solved_cells());
  ArmLatticeMask::Config loose_config = w.mask->config();
  loose_config.exact = false;
  std::unique_ptr<ArmLatticeMask> loose;
  ASSERT_TRUE(ArmLatticeMask::Create(w.spec, w.ik.get(), w.checker.get(), loose_config, &loose).ok());
  ASSERT_TRUE(loose->Prepare(w.omega).ok());
  std::mt19937 rng(38);
  int total_colliding = 0;
  for (int map = 0; map < 4; ++map) {
    std::vector<uint8_t> free;
    SetScene(RandomBoxes(&rng), &free);
    std::vector<uint8_t> out, out_loose;
    ArmLatticeMask::Stats st, st_loose;
    ASSERT_TRUE(w.mask->Apply(free, &out, &st).ok());
    ASSERT_TRUE(loose->Apply(free, &out_loose, &st_loose).ok());
    int colliding = 0;
    const std::vector<uint8_t> ref = Reference(free, &colliding);
    total_colliding += colliding;
    int missed = 0, beyond = 0, missed_loose = 0, beyond_loose = 0;
    for (int f = 0; f < w.spec.num_cells(); ++f) {
      EXPECT_LE(out[f], free[f]);  // the mask only clears
      missed += ref[f] == 0 && out[f] != 0 ? 1 : 0;
      beyond += ref[f] != 0 && out[f] == 0 ? 1 : 0;
      missed_loose += ref[f] == 0 && out_loose[f] != 0 ? 1 : 0;
      beyond_loose += ref[f] != 0 && out_loose[f] == 0 ? 1 : 0;
    }
    std::printf("map %d: %d free cells, reference rejects %d; union box hit %d, shape box %d, slice %d; exact "
                "mask: %d checked in full, %.2f ms, missed %d, beyond %d; broad-phase mask: %.2f ms, missed %d, "
                "beyond %d\n",
                map, st.cells_free, colliding, st.cells_union_hit, st.cells_shape_hit, st.cells_slice_hit,
                st.cells_exact, st.ms, missed, beyond, st_loose.ms, missed_loose, beyond_loose);
    EXPECT_EQ(missed, 0);
    EXPECT_EQ(beyond, 0);  // exact: the full check decides every candidate
    EXPECT_EQ(missed_loose, 0);
    EXPECT_EQ(st.cells_masked, colliding);
    EXPECT_LT(st.cells_exact, st.cells_free / 2) << "the bounds should spare most cells the full check";
    // The lazy verdicts (what the planner asks) equal the mask at every free cell.
    w.mask->Invalidate();
    int lazy_differs = 0;
    for (int f = 0; f < w.spec.num_cells(); ++f) {
      if (free[f] != 0 && w.mask->CellAllowed(f) != (out[f] != 0)) ++lazy_differs;
    }
    EXPECT_EQ(lazy_differs, 0);
    // The verdicts are cached for the map: again, nothing is checked in full and nothing changes.
    std::vector<uint8_t> again;
    ArmLatticeMask::Stats st2;
    ASSERT_TRUE(w.mask->Apply(free, &again, &st2).ok());
    EXPECT_EQ(again, out);
    EXPECT_EQ(st2.cells_exact, 0);
  }
  EXPECT_GT(total_colliding, 0) << "the random maps must hold cells where the arm collides";
}

TEST(ArmLatticeMask, ATallBoxMasksTheCellsWhereTheForearmPassesIt) {
  World& w = World::Get();
  ASSERT_TRUE(w.ok) << w.error;
  std::vector<uint8_t> free;
  // A 30 cm box at (0.25, 0, 0.15): TCP cells beyond it at low height put the forearm into it.
  SetScene({{{0.25, 0.0, 0.15}, {0.06, 0.06, 0.30}}}, &free);
  std::vector<uint8_t> out;
  ArmLatticeMask::Stats st;
  ASSERT_TRUE(w.mask->Apply(free, &out, &st).ok());
  EXPECT_GT(st.cells_masked, 0);
  const Cell behind{17, 0, 3};  // (0.34, 0, 0.06) m: the wrist column beside the box's far face
  ASSERT_TRUE(w.spec.in_bounds(behind));
  Vector6d q;
  ASSERT_TRUE(w.mask->CellConfiguration(behind, &q));
  EXPECT_EQ(out[w.spec.flat(behind)] == 0, w.checker->InCollision(q));
  // After the environment changes (an empty map), the verdicts are made again.
  SetScene({}, &free);
  ASSERT_TRUE(w.mask->Apply(free, &out, &st).ok());
  EXPECT_EQ(st.cells_masked, 0);
  EXPECT_EQ(out, free);
}

TEST(ArmLatticeMask, BadInputIsAnErrorNotACrash) {
  World& w = World::Get();
  ASSERT_TRUE(w.ok) << w.error;
  std::vector<uint8_t> out;
  EXPECT_EQ(w.mask->Apply(std::vector<uint8_t>(3, 1), &out).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w.mask->Apply(w.omega, nullptr).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w.mask->Prepare(std::vector<uint8_t>(3, 1)).code(), StatusCode::kInvalidArgument);
  Vector6d q;
  EXPECT_FALSE(w.mask->CellConfiguration({1000, 0, 0}, &q));
  std::unique_ptr<ArmLatticeMask> m;
  EXPECT_EQ(ArmLatticeMask::Create(w.spec, nullptr, w.checker.get(), ArmLatticeMask::Config(), &m).code(),
            StatusCode::kInvalidArgument);
  ArmLatticeMask::Config bad;
  bad.q_root[0] = std::nan("");
  EXPECT_EQ(ArmLatticeMask::Create(w.spec, w.ik.get(), w.checker.get(), bad, &m).code(), StatusCode::kInvalidArgument);
}

// The planner on the arm mask: A* paths (no model) through a scene with tall boxes need fewer
// repairs than on the TCP mask, and every lattice cell of the plan is one the arm mask allows
// (or a task waypoint / the start).
TEST(ArmLatticeMask, PlansOnTheArmMaskNeedNoMoreRepairs) {
  World& w = World::Get();
  ASSERT_TRUE(w.ok) << w.error;
  std::unique_ptr<TrajectoryTimer> timer;
  ASSERT_TRUE(TrajectoryTimer::Create(TrajectoryTimer::Config(), &timer).ok());
  AStarPlanner astar(w.spec);
  MotionPlanner plain(w.spec, nullptr, &astar, w.ik.get(), w.checker.get(), timer.get(), MotionPlanner::Config());
  MotionPlanner masked(w.spec, nullptr, &astar, w.ik.get(), w.checker.get(), timer.get(), MotionPlanner::Config());
  masked.SetArmMask(w.mask.get());
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> cx(8, 17), cy(-12, 12), cz(2, 10);
  // Goals behind the boxes as seen from the base, low: where a tool-down forearm passes over them.
  int plain_repairs = 0, masked_repairs = 0, plans = 0, plain_first_hit = 0, masked_first_hit = 0;
  for (int map = 0; map < 4; ++map) {
    std::vector<uint8_t> free;
    SetScene(RandomBoxes(&rng), &free);
    std::vector<uint8_t> arm;
    ASSERT_TRUE(w.mask->Apply(free, &arm).ok());
    for (int k = 0; k < 8; ++k) {
      Cell goal{cx(rng), cy(rng), cz(rng)};
      if (!w.spec.in_bounds(goal) || free[w.spec.flat(goal)] == 0 || arm[w.spec.flat(goal)] == 0) continue;
      TaskRequest req;
      req.task_type = "reach";
      Waypoint wp;
      wp.cell = goal;
      req.waypoints.push_back(wp);
      MotionPlan a, b;
      const bool a_ok = plain.Plan(free, w.q_home, req, &a).ok();
      const bool b_ok = masked.Plan(free, w.q_home, req, &b).ok();
      if (!a_ok || !b_ok) continue;
      ++plans;
      plain_repairs += a.collision_repairs;
      masked_repairs += b.collision_repairs;
      plain_first_hit += a.first_path_collided ? 1 : 0;
      masked_first_hit += b.first_path_collided ? 1 : 0;
      if (b.arm_mask_relaxed || b.joint_fallback_segments > 0) continue;
      for (std::size_t i = 1; i + 1 < b.lattice_path.size(); ++i) {
        EXPECT_NE(arm[w.spec.flat(b.lattice_path[i])], 0) << "map " << map << " cell " << i;
      }
    }
  }
  std::printf("%d plans: repairs %d on the TCP mask, %d on the arm mask; first paths colliding %d / %d\n", plans,
              plain_repairs, masked_repairs, plain_first_hit, masked_first_hit);
  ASSERT_GT(plans, 5);
  EXPECT_LE(masked_repairs, plain_repairs);
  EXPECT_LE(masked_first_hit, plain_first_hit);
}

}  // namespace
}  // namespace pathformer
