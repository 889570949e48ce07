#include "pathformer/kinematics/ik_solver.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <new>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "pathformer/kinematics/workspace_mask.h"

// Heap allocation counter for the "Solve does not allocate" test. (GCC 12 flags malloc/free in
// replacement operators as mismatched; they are the matching pair here.)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace pathformer {
namespace {

constexpr double kPi = 3.14159265358979323846;
using JointVector = RobotModel::JointVector;

RobotModel LoadLite6() {
  RobotModel m;
  const Status s = RobotModel::Load(PATHFORMER_DEFAULT_URDF, &m);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return m;
}

LatticeSpec PaperSpec() {
  LatticeSpec s;
  s.resolution_m = 0.02;
  s.x_min = s.y_min = -22;
  s.x_max = s.y_max = 22;
  s.z_min = 0;
  s.z_max = 34;
  return s;
}

// Omega from the Python side; without Python, the C++ computation of the same rule.
WorkspaceMask Omega(const RobotModel& model, LatticeSpec* spec) {
  WorkspaceMask omega;
  const std::string python = PATHFORMER_PYTHON;
  if (!python.empty()) {
    const std::string omega_path = testing::TempDir() + "/pathformer_ik_omega.bin";
    const std::string spec_path = testing::TempDir() + "/pathformer_ik_spec.json";
    const std::string cmd = "cd '" PATHFORMER_SOURCE_DIR "/python_train' && '" + python +
                            "' -m pathformer.workspace --dump-omega '" + omega_path +
                            "' --dump-spec '" + spec_path + "' > /dev/null";
    if (std::system(cmd.c_str()) == 0) {
      std::ifstream in(spec_path);
      const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
      std::string err;
      if (!j.is_discarded() && j.contains("lattice") &&
          ParseLatticeSpec(j["lattice"].dump(), spec, &err) &&
          WorkspaceMask::LoadRaw(omega_path, *spec, &omega).ok()) {
        std::printf("Omega from Python: %d cells\n", omega.count());
        return omega;
      }
    }
  }
  *spec = PaperSpec();
  EXPECT_TRUE(WorkspaceMask::Compute(model, *spec, WorkspaceMask::Config(), &omega).ok());
  std::printf("Omega computed in C++: %d cells\n", omega.count());
  return omega;
}

Eigen::Vector3d CellCentre(const LatticeSpec& spec, const Cell& c) {
  return Eigen::Vector3d(spec.resolution_m * c[0], spec.resolution_m * c[1],
                         spec.resolution_m * c[2]);
}

TEST(IkSolver, SolvesEveryOmegaCellToolDown) {
  const RobotModel model = LoadLite6();
  LatticeSpec spec;
  const WorkspaceMask omega = Omega(model, &spec);
  ASSERT_GT(omega.count(), 20000);
  IkSolver ik(model);
  const double margin = ik.config().limit_margin_rad;
  int n = 0, ok = 0, met = 0, outside_limits = 0, attempts_total = 0, multi_attempt = 0;
  double err_sum = 0.0, err_max = 0.0, ang_max = 0.0;
  JointVector q_prev = JointVector::Zero(), q;
  Cell prev_cell{0, 0, -100};
  const auto t0 = std::chrono::steady_clock::now();
  for (int f = 0; f < spec.num_cells(); ++f) {
    if (!omega.flat()[f]) continue;
    const Cell c = spec.unflat(f);
    // Continuity: seed with the cell below when it was just solved, as a trajectory would.
    const bool continuous =
        c[0] == prev_cell[0] && c[1] == prev_cell[1] && c[2] == prev_cell[2] + 1;
    IkSolver::Report rep;
    const JointVector seed = continuous ? q_prev : JointVector::Zero();
    const Status s = ik.SolveToolDown(CellCentre(spec, c), seed, &q, &rep);
    ++n;
    attempts_total += rep.attempts;
    if (rep.attempts > 1) ++multi_attempt;
    if (!s.ok()) {
      if (n - ok <= 5) std::printf("  failed: %s\n", s.message().c_str());
      prev_cell = {0, 0, -100};
      continue;
    }
    ++ok;
    if (rep.met_targets) ++met;
    // Verify independently with FK instead of trusting the report.
    Eigen::Isometry3d T;
    ASSERT_TRUE(model.Forward(q, &T).ok());
    const double err = (T.translation() - CellCentre(spec, c)).norm();
    err_sum += err;
    err_max = std::max(err_max, err);
    ang_max = std::max(ang_max, ToolDownAngleError(T));
    if (!model.WithinLimits(q, margin - 1e-12)) ++outside_limits;
    q_prev = q;
    prev_cell = c;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double rate = static_cast<double>(ok) / n;
  std::printf("IK over Omega: %d/%d solved (%.4f%%), %d within 0.1 mm (rest within 0.5 mm); "
              "TCP error mean %.4f mm max %.4f mm, tool angle max %.4f deg; %.1f us/solve, "
              "%.2f attempts/solve, %d cells needed restarts\n",
              ok, n, 100.0 * rate, met, 1e3 * err_sum / std::max(ok, 1), 1e3 * err_max,
              ang_max * 180.0 / kPi, 1e6 * seconds / n, static_cast<double>(attempts_total) / n,
              multi_attempt);
  EXPECT_GE(rate, 0.999);
  EXPECT_LE(err_max, 1e-3);
  EXPECT_LT(ang_max, 0.5 * kPi / 180.0);
  EXPECT_EQ(outside_limits, 0);
}

TEST(IkSolver, SolvesOmegaCellsFromAnUnrelatedSeed) {
  // Without continuity (a seed far from any solution) the restarts must do the work.
  const RobotModel model = LoadLite6();
  LatticeSpec spec;
  const WorkspaceMask omega = Omega(model, &spec);
  IkSolver ik(model);
  JointVector seed;
  seed << 2.0, -1.5, 4.0, 1.0, -1.5, 3.0;
  int n = 0, ok = 0;
  JointVector q;
  for (int f = 0; f < spec.num_cells(); f += 7) {  // every 7th cell: ~4000 targets
    if (!omega.flat()[f]) continue;
    ++n;
    if (ik.SolveToolDown(CellCentre(spec, spec.unflat(f)), seed, &q).ok()) ++ok;
  }
  std::printf("IK from an unrelated seed: %d/%d (%.3f%%)\n", ok, n, 100.0 * ok / n);
  EXPECT_GE(static_cast<double>(ok) / n, 0.999);
}

TEST(IkSolver, ConsecutiveTargetsGiveContinuousJoints) {
  const RobotModel model = LoadLite6();
  IkSolver ik(model);
  JointVector q = JointVector::Zero(), q_next;
  ASSERT_TRUE(ik.SolveToolDown({0.2, -0.15, 0.1}, q, &q).ok());
  double max_jump = 0.0;
  for (int i = 1; i <= 150; ++i) {  // 2 mm steps along +y, 0.3 m in all
    const Eigen::Vector3d p(0.2, -0.15 + 0.002 * i, 0.1);
    ASSERT_TRUE(ik.SolveToolDown(p, q, &q_next).ok()) << i;
    max_jump = std::max(max_jump, (q_next - q).cwiseAbs().maxCoeff());
    q = q_next;
  }
  std::printf("2 mm steps: largest joint change %.4f rad\n", max_jump);
  EXPECT_LT(max_jump, 0.05);
}

TEST(IkSolver, GivenYawAndFullPose) {
  const RobotModel model = LoadLite6();
  IkSolver ik(model);
  JointVector q;
  Eigen::Isometry3d T;
  for (double yaw : {-2.5, -1.0, 0.0, 0.7, 3.0}) {
    const Eigen::Vector3d p(0.25, 0.1, 0.12);
    ASSERT_TRUE(ik.SolveToolDownYaw(p, yaw, JointVector::Zero(), &q).ok()) << yaw;
    ASSERT_TRUE(model.Forward(q, &T).ok());
    EXPECT_LT((T.translation() - p).norm(), 1e-4);
    EXPECT_LT(ToolDownAngleError(T), 1e-3);
    EXPECT_LT(std::abs(std::remainder(ToolYaw(T) - yaw, 2 * kPi)), 1e-3) << yaw;
  }
  // Full pose round trip: poses of random in-limit configurations, solved from the zero pose.
  std::mt19937 rng(3);
  int ok = 0;
  for (int n = 0; n < 100; ++n) {
    JointVector q_true;
    for (int i = 0; i < 6; ++i) {
      const double lo = std::max(model.lower_rad()[i], -kPi) + 0.05;
      const double hi = std::min(model.upper_rad()[i], kPi) - 0.05;
      q_true[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    Eigen::Isometry3d T_target;
    ASSERT_TRUE(model.Forward(q_true, &T_target).ok());
    if (!ik.SolvePose(T_target, JointVector::Zero(), &q).ok()) continue;
    ++ok;
    ASSERT_TRUE(model.Forward(q, &T).ok());
    EXPECT_LT((T.translation() - T_target.translation()).norm(), 1e-4);
    EXPECT_LT(Eigen::AngleAxisd(T.linear().transpose() * T_target.linear()).angle(), 1e-3);
    EXPECT_TRUE(model.WithinLimits(q, ik.config().limit_margin_rad - 1e-12));
  }
  std::printf("full-pose round trips: %d/100\n", ok);
  EXPECT_GE(ok, 99);
}

TEST(IkSolver, IsDeterministicAndDoesNotAllocate) {
  const RobotModel model = LoadLite6();
  IkSolver ik(model);
  JointVector seed;
  seed << 2.0, -1.5, 4.0, 1.0, -1.5, 3.0;  // forces restarts
  JointVector q1, q2;
  IkSolver::Report r1, r2;
  const Eigen::Vector3d p(-0.3, 0.2, 0.05);
  ASSERT_TRUE(ik.SolveToolDown(p, seed, &q1, &r1).ok());
  ASSERT_TRUE(ik.SolveToolDown({0.3, 0.0, 0.3}, JointVector::Zero(), &q2).ok());  // other work
  ASSERT_TRUE(ik.SolveToolDown(p, seed, &q2, &r2).ok());
  EXPECT_EQ(q1, q2);
  EXPECT_EQ(r1.attempts, r2.attempts);
  const long before = g_allocations.load();
  for (int i = 0; i < 100; ++i) {
    ik.SolveToolDown(p + Eigen::Vector3d(0.0, 0.001 * i, 0.0), seed, &q1);
    ik.SolveToolDownYaw(p, 0.01 * i, q1, &q2);
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(IkSolver, BadInputs) {
  const RobotModel model = LoadLite6();
  IkSolver ik(model);
  JointVector q = JointVector::Constant(7.0), q_seed = JointVector::Zero();
  const JointVector untouched = q;
  // Far outside the reach sphere: rejected at once.
  Status s = ik.SolveToolDown({2.0, 0.0, 0.1}, q_seed, &q);
  EXPECT_EQ(s.code(), StatusCode::kNoSolution);
  EXPECT_NE(s.message().find("reach"), std::string::npos) << s.message();
  // Inside the reach sphere but not tool down (the wrist would be 0.64 m from the shoulder):
  // every restart is tried, then it fails.
  IkSolver::Report rep;
  s = ik.SolveToolDown({0.0, 0.05, 0.75}, q_seed, &q, &rep);
  EXPECT_EQ(s.code(), StatusCode::kNoSolution) << s.ToString();
  EXPECT_EQ(rep.attempts, 1 + ik.config().restarts);
  EXPECT_FALSE(s.message().empty());
  EXPECT_EQ(q, untouched);
  const double nan = std::nan("");
  EXPECT_EQ(ik.SolveToolDown({nan, 0.0, 0.2}, q_seed, &q).code(), StatusCode::kInvalidArgument);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ik.SolveToolDown({0.3, 0.0, inf}, q_seed, &q).code(), StatusCode::kInvalidArgument);
  JointVector bad_seed = q_seed;
  bad_seed[3] = nan;
  EXPECT_EQ(ik.SolveToolDown({0.3, 0.0, 0.2}, bad_seed, &q).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ik.SolveToolDownYaw({0.3, 0.0, 0.2}, nan, q_seed, &q).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(ik.SolveToolDown({0.3, 0.0, 0.2}, q_seed, nullptr).code(),
            StatusCode::kInvalidArgument);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() *= 2.0;  // not a rotation
  EXPECT_EQ(ik.SolvePose(T, q_seed, &q).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(q, untouched);
  // A seed outside the joint limits is clamped, not rejected.
  JointVector wild = JointVector::Constant(10.0);
  EXPECT_TRUE(ik.SolveToolDown({0.3, 0.0, 0.2}, wild, &q).ok());
  EXPECT_TRUE(model.WithinLimits(q, ik.config().limit_margin_rad - 1e-12));
  // An unloaded model.
  IkSolver empty{RobotModel()};
  EXPECT_EQ(empty.SolveToolDown({0.3, 0.0, 0.2}, q_seed, &q).code(),
            StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace pathformer
