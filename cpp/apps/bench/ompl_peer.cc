#include "ompl_peer.h"

#include <string>

#include "bench_stats.h"
#include "pathformer/lattice/lattice_default.h"

namespace pathformer::bench {

struct OmplPeer::Impl {
  std::unique_ptr<JointSpacePlanner> planner;
};

OmplPeer::~OmplPeer() = default;

Status OmplPeer::Create(const RobotModel& model, CollisionChecker* checker, const Config& config,
                        std::unique_ptr<OmplPeer>* out) {
  if (checker == nullptr || out == nullptr) return InvalidArgument("OmplPeer: null checker or output");
  if (!(config.time_limit_s > 0.0) || !(config.max_joint_step_rad > 0.0) || !(config.simplify_time_s >= 0.0) ||
      !(config.waypoint_step_rad > 0.0)) {
    return InvalidArgument("OmplPeer: time limit and joint step must be positive");
  }
  JointSpacePlanner::Config jc;
  jc.time_limit_s = config.time_limit_s;
  jc.max_joint_step_rad = config.max_joint_step_rad;
  jc.simplify_time_s = config.simplify_time_s;
  jc.waypoint_step_rad = config.simplify_time_s > 0.0 ? config.waypoint_step_rad : 1e3;  // raw: no resampling
  jc.constrain_tcp = false;      // joint limits and collisions only
  jc.seed = config.seed;
  std::unique_ptr<OmplPeer> peer(new OmplPeer());
  peer->impl_ = std::make_unique<Impl>();
  Status s = JointSpacePlanner::Create(model, checker, DefaultLatticeSpec(), jc, &peer->impl_->planner);
  if (!s.ok()) return s;
  *out = std::move(peer);
  return Status::Ok();
}

Status OmplPeer::Solve(const std::vector<Vector6d>& q, Result* result) {
  if (result == nullptr) return InvalidArgument("OmplPeer::Solve: null result");
  *result = Result();
  if (q.size() < 2) return InvalidArgument("OmplPeer::Solve: needs a start and at least one goal");
  for (const Vector6d& v : q) {
    if (!v.allFinite()) return InvalidArgument("OmplPeer::Solve: non-finite configuration");
  }
  static const std::vector<std::uint8_t> kNoRegion;
  Stopwatch sw;
  std::vector<Vector6d> path;
  for (std::size_t k = 1; k < q.size(); ++k) {
    ++result->segments_planned;
    JointSpacePlanner::Stats st;
    const Status s = impl_->planner->Plan(kNoRegion, q[k - 1], q[k], &path, &st);
    result->states_checked += st.states_checked;
    if (s.ok()) {
      ++result->segments_solved;
      result->solve_ms += st.solve_ms;
      result->simplify_ms += st.simplify_ms;
      result->collision_ms += st.collision_ms;
      result->raw_paths.push_back(std::move(st.raw_path));
      if (impl_->planner->config().simplify_time_s > 0.0) result->simplified_paths.push_back(path);
      continue;
    }
    if (s.code() == StatusCode::kInternal) return s;
    const bool start = s.message().find("the start") != std::string::npos;
    result->failure = s.code() == StatusCode::kNoSolution ? "timeout" : start ? "invalid_start" : "invalid_goal";
    break;
  }
  // The simplifier is reported on its own: the headline stays the raw RRTConnect query.
  result->wall_ms = sw.WallMs() - result->simplify_ms;
  result->cpu_ms = sw.CpuMs() - result->simplify_ms;
  result->success = result->segments_solved == static_cast<int>(q.size()) - 1;
  return Status::Ok();
}

}  // namespace pathformer::bench
