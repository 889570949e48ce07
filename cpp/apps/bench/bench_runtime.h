// pathformer_bench: the runtime's components under test, configured as pathformer_rt configures
// them (defaults), plus the side-by-side variants the report compares them with (decoders with
// and without speculation, pruning, closed set; planners with and without the detour retry, the
// dead-end stop, the model) and the OMPL peer. Built once per run; everything borrows from here.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "bench_args.h"
#include "bench_workload.h"
#include "ompl_peer.h"
#include "pathformer/collision/collision_checker.h"
#include "pathformer/kinematics/ik_solver.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/planning/astar.h"
#include "pathformer/planning/joint_space_planner.h"
#include "pathformer/planning/lattice_decoder.h"
#include "pathformer/planning/motion_planner.h"
#include "pathformer/policy/onnx_policy.h"
#include "pathformer/trajectory/trajectory_timer.h"

namespace pathformer::bench {

constexpr int kRetryBeamWidth = 5;  // the runtime's retry beam (planning.retry_beam_width)
// The wide beam's frontier: {width, tokens per call (0 = no cap)}, timed beside its own config.
struct WideVariant {
  int width;
  int tokens;
};
constexpr WideVariant kWideFrontier[] = {{8, 0}, {8, 32}, {12, 24}, {12, 32}, {12, 64}, {16, 48}};
constexpr int kWideCapTokens = 0;  // decode.wide_beam_tokens_uncapped: no cap, side by side  // the wide beam's width, timed beside its own

struct BenchRuntime {
  RobotModel model;
  std::unique_ptr<IkSolver> ik;
  std::unique_ptr<CollisionChecker> checker;
  // The same model without the sliced broad phase: the side-by-side reference of the collision
  // section (same verdicts expected).
  std::unique_ptr<CollisionChecker> checker_unsliced;
  std::unique_ptr<TrajectoryTimer> timer;
  OnnxPolicy::Config pc;  // the cold policy's configuration (reported)
  // Cold: every decode encodes its scene prefix (the headline figures). The warm policy keeps
  // the runtime's scene-prefix cache (the same map as the previous plan).
  std::unique_ptr<OnnxPolicy> policy, warm_policy;
  std::string model_source;
  int draft = 0;  // speculative draft of every speculative decoder
  // Model-alone decoders, side by side.
  LatticeDecoder::Config sc, ssc, bsc, bpc, bpsc;  // reported configurations
  std::unique_ptr<LatticeDecoder> greedy, greedy_spec, greedy_spec_straight, beam, beam_rollout, beam_rollout_ref, beam_rollout_shared, beam_spec,
      beam_pruned, beam_pruned_spec, beam_pruned_spec_open, beam_pruned_spec_fixed;
  // The wide beam (WideBeamConfig, speculative) and its one-token reference (same width and
  // pruning, one token per row and call: the paths it must equal).
  LatticeDecoder::Config wbc;
  std::unique_ptr<LatticeDecoder> beam_wide, beam_wide_ref;
  // The wide beam's frontier: the same rules at the widths and caps of kWideFrontier.
  std::vector<std::unique_ptr<LatticeDecoder>> beam_wide_frontier;
  // The wide beam without its cap on tokens per call (Config::beam_draft_tokens = kWideCapTokens).
  std::unique_ptr<LatticeDecoder> beam_wide_uncapped;
  // The runtime's decoders (speculative greedy, pruned speculative retry beam), cold and warm.
  std::unique_ptr<LatticeDecoder> plan_decoder, warm_decoder, plan_retry, warm_retry, plan_retry_loop;
  std::unique_ptr<AStarPlanner> astar, plan_astar;
  // The full plan: the runtime's planner, and the same pipeline on A* paths, warm, without the
  // dead-end stop, with the detour retry.
  std::unique_ptr<MotionPlanner> planner, astar_planner, warm_planner, loop_planner, detour_planner;
  // The runtime's planner with the bounded collision check (BoundedPathChecker) instead of the
  // dense one: the check's cost side by side.
  std::unique_ptr<MotionPlanner> bounded_planner;
  // The bounded check on its own, for the collision section (the same checker).
  std::unique_ptr<BoundedPathChecker> bounded;
  // The arm-aware lattice mask of the runtime's planners (null with --no-arm-mask), its IK sweep
  // over the TCP region made once here (arm_mask_prepare_ms), and the runtime's planner without
  // it, side by side.
  std::unique_ptr<ArmLatticeMask> arm_mask;
  double arm_mask_prepare_ms = 0.0;
  std::unique_ptr<MotionPlanner> tcp_mask_planner;
  // The runtime's planner with the wide beam as its first decoder (pathformer_cmd's default
  // request), the same requests side by side.
  std::unique_ptr<LatticeDecoder> plan_wide_decoder;
  std::unique_ptr<MotionPlanner> wide_planner;
  // The runtime's planner without the any-angle smoothing, and with its shortest-chain method
  // instead of the greedy one (MotionPlanner::Config::smooth_path / smoother), side by side.
  std::unique_ptr<MotionPlanner> unsmoothed_planner, shortest_planner;
  OmplPeer::Config oc;
  std::unique_ptr<OmplPeer> ompl;
  std::unique_ptr<JointSpacePlanner> joint;  // the runtime's last resort
  std::vector<uint8_t> tcp_region;           // its TCP region
  Vector6d q_home = Vector6d::Zero();        // the twin's home: TCP (0.2, 0, 0.2) m, tool down
};

// Builds *rt for the lattice of w (the planners borrow rt's members: rt must not move after).
// On failure the Status message is the whole error text, as pathformer_bench prints it.
Status BuildRuntime(const Args& args, const Workload& w, BenchRuntime* rt);

}  // namespace pathformer::bench
