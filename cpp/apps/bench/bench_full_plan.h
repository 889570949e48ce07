// pathformer_bench: the full-plan measurement. Per request: IK per waypoint of the expert path,
// then the runtime's MotionPlanner (decode -> IK -> timing -> collision, beam retry, A*
// fallback, joint-space last resort) with its breakdown, and beside it the same planner with
// the bounded collision check instead of the dense one, warm
// (scene prefix cached), with the detour retry, without the dead-end stop, and on A* paths.
// The report's "ik" and "full_plan" sections; each successful plan goes to the collision
// section (bench_collision.h).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "bench_collision.h"
#include "bench_runtime.h"
#include "bench_selection.h"
#include "bench_stats.h"

namespace pathformer::bench {

// True when a lattice path passes through a cell twice within one leg (a run of one phase): a
// loop the arm would drive. (Legs may share cells: a pick rises along the cells it came down.)
bool HasCycleWithinLeg(const std::vector<Cell>& path, const std::vector<int>& phases);

class FullPlanMeasurement {
 public:
  // IK per cell of the expert path t, seeded by the previous solution.
  void MeasureIk(BenchRuntime& rt, const LatticeSpec& L, const CorpusTrajectory& t, const Vector6d& q_start);
  // Every planner on request i; *planned / *plan_ms: the runtime planner's outcome (the OMPL
  // peer pairs requests both solved).
  void Measure(BenchRuntime& rt, const Workload& w, const Selected& sel, PlanCollisionCheck* collision,
               bool* planned, double* plan_ms);

  Json IkJson() const;
  Json ToJson(const BenchRuntime& rt, int n_bench) const;  // the "full_plan" section
  // The successful plans' parts (decode, A*, IK, collision, timing, joint space), p50 / p99.
  Json BreakdownJson() const;
  // The runtime planner's plan of the last Measure() (segments empty when it failed).
  const MotionPlan& last_plan() const { return last_plan_; }

  const std::vector<double>& plan_ms() const { return plan_ms_; }
  const std::vector<double>& astar_paths_ms() const { return aplan_ms_; }
  const std::vector<double>& warm_ms() const { return warm_plan_ms_; }
  int plan_ok() const { return plan_ok_; }
  int warm_ok() const { return warm_plan_ok_; }

 private:
  std::vector<double> ik_ms_;
  int ik_ok_ = 0, ik_n_ = 0;
  std::vector<double> plan_ms_, plan_cpu_ms_, plan_ok_ms_, plan_decode_ms_, plan_astar_ms_, plan_ik_ms_,
      plan_collision_ms_, plan_timing_ms_;
  int plan_ok_ = 0, plan_model_ok_ = 0, plan_fallback_ = 0, plan_ok_by_model_ = 0;
  int plan_retry_n_ = 0, plan_retry_ok_ = 0;
  std::vector<double> plan_max_dev_, plan_configs_, plan_repairs_;  // spline deviation from the checked polyline, rad
  int plan_segments_ = 0, plan_joint_segments_ = 0, plan_joint_plans_ = 0;
  std::vector<double> plan_joint_ms_;
  std::vector<double> plan_local_repairs_, plan_reused_;
  std::map<std::string, int> joint_reasons_;  // why plans went to the joint-space pass
  MotionPlan last_plan_;
  std::vector<double> warm_plan_ms_;
  // The same planner with the bounded collision check (bench_runtime.h), side by side.
  std::vector<double> bounded_ms_, bounded_collision_ms_, bounded_timing_ms_, bounded_configs_, bounded_repairs_;
  int bounded_ok_ = 0;
  std::vector<double> loop_plan_ms_, loop_decode_ms_, plan_all_decode_ms_;
  int loop_plan_ok_ = 0, loop_fallback_ = 0, loop_cycles_ = 0, plan_cycles_ = 0;
  // Detour retry: lattice cells of the plans over the A* plan's (all three successful and without
  // joint-space segments, which replace lattice cells), without and with it.
  std::vector<double> dt_plan_ms_, cells_over_astar_, dt_cells_over_astar_;
  int plan_detour_ = 0, plan_detour_kept_ = 0, dt_plan_ok_ = 0, dt_joint_ = 0;
  int warm_plan_ok_ = 0;
  std::map<std::string, int> plan_failures_;
  std::vector<double> aplan_ms_;
  // The arm-aware mask of the runtime's planner, and the same planner without it.
  std::vector<double> arm_mask_ms_, arm_mask_checks_;
  int first_path_collided_ = 0, arm_relaxed_ = 0;
  std::vector<double> tcp_ms_, tcp_repairs_;
  int tcp_ok_ = 0, tcp_first_collided_ = 0, tcp_joint_ = 0;
  // The runtime's planner with the wide beam first (RuntimeBenchmark: side by side).
  std::vector<double> wide_ms_, wide_cpu_ms_, wide_decode_ms_, wide_repairs_;
  int wide_ok_ = 0, wide_model_ok_ = 0, wide_joint_ = 0, wide_first_collided_ = 0;
  // Any-angle smoothing: the headline's smoothed legs, fallbacks and cost; the planner without
  // it and with the shortest-chain method, side by side (each with its last plan, for the path
  // quality against OMPL; segments empty when it failed).
  std::vector<double> plan_smooth_ms_, plan_smoothed_legs_, plan_smooth_fallbacks_;
  struct Variant {
    std::vector<double> ms, ok_ms, smooth_ms, ik_ms, collision_ms, timing_ms, configs, repairs, fallbacks;
    int ok = 0, joint = 0, in_collision = 0;
    MotionPlan last;
    bool last_ok = false;
  };
  Variant unsmoothed_, shortest_;
  void MeasureVariant(BenchRuntime& rt, MotionPlanner* planner, const Workload& w, int i, const Vector6d& q_start,
                      Variant* v);
  static Json VariantJson(const Variant& v, int n_bench);

 public:
  // The last plans of the variants without smoothing and with the shortest-chain smoothing (null
  // when that plan failed).
  const MotionPlan* last_unsmoothed() const { return unsmoothed_.last_ok ? &unsmoothed_.last : nullptr; }
  const MotionPlan* last_shortest() const { return shortest_.last_ok ? &shortest_.last : nullptr; }

 private:
  int aplan_ok_ = 0;
};

}  // namespace pathformer::bench
