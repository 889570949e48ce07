#include "pathformer/planning/joint_space_planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>
#include <string>

#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

namespace pathformer {

namespace ob = ompl::base;
namespace og = ompl::geometric;

struct JointSpacePlanner::Impl {
  const RobotModel* model = nullptr;
  CollisionChecker* checker = nullptr;
  LatticeSpec lattice;
  std::shared_ptr<ob::RealVectorStateSpace> space;
  std::unique_ptr<og::SimpleSetup> setup;
  // Per query (read by the validity checker).
  const std::vector<std::uint8_t>* tcp_free = nullptr;
  Eigen::Vector3d p_start_m = Eigen::Vector3d::Zero(), p_goal_m = Eigen::Vector3d::Zero();
  double endpoint_radius_m = 0.0;
  int states_checked = 0;
  double collision_ms = 0.0;

  bool constrain_tcp = true;

  bool Free(const Vector6d& q) {
    const auto t0 = std::chrono::steady_clock::now();
    const bool free = !checker->InCollision(q);
    collision_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return free;
  }

  bool Valid(const Vector6d& q) {
    ++states_checked;
    if (!model->WithinLimits(q)) return false;
    if (!constrain_tcp) return Free(q);
    Eigen::Isometry3d T;
    if (!model->Forward(q, &T).ok()) return false;
    const Eigen::Vector3d p = T.translation();
    const bool near_end = (p - p_start_m).norm() <= endpoint_radius_m || (p - p_goal_m).norm() <= endpoint_radius_m;
    if (!near_end) {
      Cell c;
      for (int a = 0; a < 3; ++a) c[a] = static_cast<int>(std::lround(p[a] / lattice.resolution_m));
      if (!lattice.in_bounds(c) || (*tcp_free)[lattice.flat(c)] == 0) return false;
    }
    return Free(q);
  }
};

JointSpacePlanner::~JointSpacePlanner() = default;

Status JointSpacePlanner::Create(const RobotModel& model, CollisionChecker* checker, const LatticeSpec& lattice,
                                 const Config& config, std::unique_ptr<JointSpacePlanner>* out) {
  if (checker == nullptr || out == nullptr) return InvalidArgument("JointSpacePlanner: null checker or output");
  if (!model.loaded()) return InvalidArgument("JointSpacePlanner: robot model not loaded");
  if (!(config.time_limit_s > 0.0) || !(config.max_joint_step_rad > 0.0) || !(config.waypoint_step_rad > 0.0) ||
      !(config.simplify_time_s >= 0.0) || !(config.endpoint_free_radius_m >= 0.0)) {
    return InvalidArgument("JointSpacePlanner: time limit and steps must be positive");
  }
  try {
    // OMPL's RNG seed must be set before any sampler exists, once per process.
    static std::once_flag seeded;
    std::call_once(seeded, [&] {
      ompl::msg::noOutputHandler();
      ompl::RNG::setSeed(config.seed);
    });
    std::unique_ptr<JointSpacePlanner> p(new JointSpacePlanner());
    p->config_ = config;
    p->impl_ = std::make_unique<Impl>();
    Impl& m = *p->impl_;
    m.model = &model;
    m.checker = checker;
    m.lattice = lattice;
    m.space = std::make_shared<ob::RealVectorStateSpace>(RobotModel::kDof);
    ob::RealVectorBounds bounds(RobotModel::kDof);
    for (int i = 0; i < RobotModel::kDof; ++i) {
      bounds.setLow(i, model.lower_rad()[i]);
      bounds.setHigh(i, model.upper_rad()[i]);
    }
    m.space->setBounds(bounds);
    m.setup = std::make_unique<og::SimpleSetup>(m.space);
    Impl* impl = &m;
    m.setup->setStateValidityChecker([impl](const ob::State* s) {
      const double* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
      return impl->Valid(Eigen::Map<const Vector6d>(v));
    });
    // OMPL's resolution is a fraction of the space's extent.
    m.setup->getSpaceInformation()->setStateValidityCheckingResolution(
        std::min(1.0, config.max_joint_step_rad / m.space->getMaximumExtent()));
    m.setup->setPlanner(std::make_shared<og::RRTConnect>(m.setup->getSpaceInformation()));
    m.setup->setup();
    *out = std::move(p);
  } catch (const std::exception& e) {
    return Internal(std::string("JointSpacePlanner: OMPL setup failed: ") + e.what());
  }
  return Status::Ok();
}

Status JointSpacePlanner::Plan(const std::vector<std::uint8_t>& tcp_free, const Vector6d& q_start,
                               const Vector6d& q_goal, std::vector<Vector6d>* path, Stats* stats) {
  if (path == nullptr) return InvalidArgument("JointSpacePlanner::Plan: null path");
  path->clear();
  Impl& m = *impl_;
  m.constrain_tcp = config_.constrain_tcp;
  if (config_.constrain_tcp && static_cast<int>(tcp_free.size()) != m.lattice.num_cells()) {
    return InvalidArgument("JointSpacePlanner::Plan: free mask has the wrong size");
  }
  if (!q_start.allFinite() || !q_goal.allFinite()) return InvalidArgument("JointSpacePlanner::Plan: non-finite configuration");
  const auto t0 = std::chrono::steady_clock::now();
  Eigen::Isometry3d Ts, Tg;
  if (!m.model->Forward(q_start, &Ts).ok() || !m.model->Forward(q_goal, &Tg).ok()) {
    return InvalidArgument("JointSpacePlanner::Plan: forward kinematics failed");
  }
  m.tcp_free = &tcp_free;
  m.p_start_m = Ts.translation();
  m.p_goal_m = Tg.translation();
  m.endpoint_radius_m = config_.endpoint_free_radius_m;
  m.states_checked = 0;
  m.collision_ms = 0.0;
  auto ms_since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
  };
  double solve_ms = 0.0, simplify_ms = 0.0;
  std::vector<Vector6d> unsimplified;
  // Endpoints first, with the reason (OMPL would only time out on an invalid goal).
  for (const auto& [q, name] : {std::pair<const Vector6d&, const char*>{q_start, "start"}, {q_goal, "goal"}}) {
    if (!m.model->WithinLimits(q)) return InvalidArgument(std::string("joint-space fallback: the ") + name + " is outside the joint limits");
    CollisionReport rep;
    if (m.checker->InCollision(q, &rep)) {
      return InvalidArgument(std::string("joint-space fallback: the ") + name + " is in collision: " + rep.ToString());
    }
  }
  std::vector<Vector6d> raw;
  try {
    ob::ScopedState<ob::RealVectorStateSpace> start(m.space), goal(m.space);
    for (int i = 0; i < RobotModel::kDof; ++i) {
      start[i] = q_start[i];
      goal[i] = q_goal[i];
    }
    m.setup->clear();
    m.setup->setStartAndGoalStates(start, goal);
    const auto t_solve = std::chrono::steady_clock::now();
    const ob::PlannerStatus st = m.setup->solve(config_.time_limit_s);
    solve_ms = ms_since(t_solve);
    if (st == ob::PlannerStatus::INVALID_START) return InvalidArgument("joint-space fallback: the start configuration is invalid");
    if (st == ob::PlannerStatus::INVALID_GOAL) return InvalidArgument("joint-space fallback: the goal configuration is invalid");
    if (st != ob::PlannerStatus::EXACT_SOLUTION) {
      char buf[96];
      std::snprintf(buf, sizeof(buf), "joint-space fallback: RRTConnect found no path within %.2f s", config_.time_limit_s);
      return NoSolution(buf);
    }
    if (stats != nullptr) {
      const og::PathGeometric& rrt = m.setup->getSolutionPath();
      for (std::size_t i = 0; i < rrt.getStateCount(); ++i) {
        unsimplified.push_back(Eigen::Map<const Vector6d>(rrt.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values));
      }
    }
    if (config_.simplify_time_s > 0.0) {
      const auto t_simplify = std::chrono::steady_clock::now();
      m.setup->simplifySolution(config_.simplify_time_s);
      simplify_ms = ms_since(t_simplify);
    }
    const og::PathGeometric& sol = m.setup->getSolutionPath();
    for (std::size_t i = 0; i < sol.getStateCount(); ++i) {
      const double* v = sol.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values;
      raw.push_back(Eigen::Map<const Vector6d>(v));
    }
  } catch (const std::exception& e) {
    return Internal(std::string("joint-space fallback: OMPL failed: ") + e.what());
  }
  if (raw.size() < 2) return Internal("joint-space fallback: degenerate solution path");
  raw.front() = q_start;  // exact endpoints (OMPL copies them, keep them bit-identical)
  raw.back() = q_goal;
  // Resample every edge at <= waypoint_step_rad (inf-norm).
  path->push_back(raw.front());
  for (std::size_t k = 0; k + 1 < raw.size(); ++k) {
    const Vector6d d = raw[k + 1] - raw[k];
    const int n = std::max(1, static_cast<int>(std::ceil(d.cwiseAbs().maxCoeff() / config_.waypoint_step_rad)));
    for (int j = 1; j <= n; ++j) path->push_back(j == n ? raw[k + 1] : Vector6d(raw[k] + (static_cast<double>(j) / n) * d));
  }
  if (stats != nullptr) {
    stats->plan_ms = ms_since(t0);
    stats->solve_ms = solve_ms;
    stats->simplify_ms = simplify_ms;
    stats->collision_ms = m.collision_ms;
    stats->raw_path = std::move(unsimplified);
    stats->states_checked = m.states_checked;
    stats->raw_waypoints = static_cast<int>(raw.size());
  }
  return Status::Ok();
}

}  // namespace pathformer
