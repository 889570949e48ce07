#include "ompl_peer.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <string>

#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "bench_stats.h"

namespace pathformer::bench {

namespace ob = ompl::base;
namespace og = ompl::geometric;

struct OmplPeer::Impl {
  Config config;
  CollisionChecker* checker = nullptr;
  std::shared_ptr<ob::RealVectorStateSpace> space;
  std::unique_ptr<og::SimpleSetup> setup;
};

OmplPeer::~OmplPeer() = default;

Status OmplPeer::Create(const RobotModel& model, CollisionChecker* checker, const Config& config,
                        std::unique_ptr<OmplPeer>* out) {
  if (checker == nullptr || out == nullptr) return InvalidArgument("OmplPeer: null checker or output");
  if (!(config.time_limit_s > 0.0) || !(config.max_joint_step_rad > 0.0)) {
    return InvalidArgument("OmplPeer: time limit and joint step must be positive");
  }
  try {
    ompl::msg::noOutputHandler();
    ompl::RNG::setSeed(config.seed);
    std::unique_ptr<OmplPeer> peer(new OmplPeer());
    peer->impl_ = std::make_unique<Impl>();
    Impl& m = *peer->impl_;
    m.config = config;
    m.checker = checker;
    m.space = std::make_shared<ob::RealVectorStateSpace>(RobotModel::kDof);
    ob::RealVectorBounds bounds(RobotModel::kDof);
    for (int i = 0; i < RobotModel::kDof; ++i) {
      bounds.setLow(i, model.lower_rad()[i]);
      bounds.setHigh(i, model.upper_rad()[i]);
    }
    m.space->setBounds(bounds);
    m.setup = std::make_unique<og::SimpleSetup>(m.space);
    CollisionChecker* c = checker;
    m.setup->setStateValidityChecker([c](const ob::State* s) {
      const double* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
      const Vector6d q = Eigen::Map<const Vector6d>(v);
      return !c->InCollision(q);
    });
    // The resolution is a fraction of the space's extent (the diagonal of the joint box).
    const double extent = m.space->getMaximumExtent();
    m.setup->getSpaceInformation()->setStateValidityCheckingResolution(
        std::min(1.0, config.max_joint_step_rad / extent));
    m.setup->setPlanner(std::make_shared<og::RRTConnect>(m.setup->getSpaceInformation()));
    m.setup->setup();
    *out = std::move(peer);
  } catch (const std::exception& e) {
    return Internal(std::string("OMPL setup failed: ") + e.what());
  }
  return Status::Ok();
}

Status OmplPeer::Solve(const std::vector<Vector6d>& q, Result* result) {
  if (result == nullptr) return InvalidArgument("OmplPeer::Solve: null result");
  *result = Result();
  if (q.size() < 2) return InvalidArgument("OmplPeer::Solve: needs a start and at least one goal");
  for (const Vector6d& v : q) {
    if (!v.allFinite()) return InvalidArgument("OmplPeer::Solve: non-finite configuration");
  }
  Impl& m = *impl_;
  Stopwatch sw;
  try {
    ob::ScopedState<ob::RealVectorStateSpace> start(m.space), goal(m.space);
    for (std::size_t k = 1; k < q.size(); ++k) {
      for (int i = 0; i < RobotModel::kDof; ++i) {
        start[i] = q[k - 1][i];
        goal[i] = q[k][i];
      }
      ++result->segments_planned;
      m.setup->clear();  // forget the previous query's trees
      m.setup->setStartAndGoalStates(start, goal);
      const ob::PlannerStatus st = m.setup->solve(m.config.time_limit_s);
      if (st == ob::PlannerStatus::EXACT_SOLUTION) {
        ++result->segments_solved;
        continue;
      }
      result->failure = st == ob::PlannerStatus::INVALID_START  ? "invalid_start"
                        : st == ob::PlannerStatus::INVALID_GOAL ? "invalid_goal"
                                                                : "timeout";
      break;
    }
  } catch (const std::exception& e) {
    return Internal(std::string("OMPL solve failed: ") + e.what());
  }
  result->wall_ms = sw.WallMs();
  result->cpu_ms = sw.CpuMs();
  result->success = result->segments_solved == static_cast<int>(q.size()) - 1;
  return Status::Ok();
}

}  // namespace pathformer::bench
