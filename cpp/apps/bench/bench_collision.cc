#include "bench_collision.h"

#include <cstdio>

namespace pathformer::bench {

void PlanCollisionCheck::Measure(BenchRuntime& rt, const MotionPlan& plan, const std::string& id) {
  // FCL over what is executed (every segment's timed samples, CheckSampledPath), timed on its
  // own; and the joint polyline through the waypoints (CheckPath), for comparison.
  CollisionChecker* checker = rt.checker.get();
  PathReport prep;
  int configs = 0;
  bool executed_free = true;
  seg_results_.clear();  // per segment: free, first colliding sample, configurations checked
  Stopwatch sw;
  for (const MotionSegment& seg : plan.segments) {
    if (seg.trajectory.size() == 0) continue;
    const bool free_seg = checker->CheckSampledPath(seg.trajectory.q, &prep).ok();
    executed_free = free_seg && executed_free;
    configs += prep.num_configurations_checked;
    seg_results_.push_back({free_seg ? 1 : 0, prep.segment_index, prep.num_configurations_checked});
  }
  check_ms_.push_back(sw.WallMs());
  check_configs_.push_back(configs);
  {  // side by side: the same checks without the sliced broad phase; every result must agree
    PathReport ref;
    std::size_t k = 0;
    sw.Restart();
    for (const MotionSegment& seg : plan.segments) {
      if (seg.trajectory.size() == 0) continue;
      const bool free_seg = rt.checker_unsliced->CheckSampledPath(seg.trajectory.q, &ref).ok();
      const std::array<int, 3> r{free_seg ? 1 : 0, ref.segment_index, ref.num_configurations_checked};
      check_unsliced_mismatch_ += r != seg_results_[k++];
    }
    check_unsliced_ms_.push_back(sw.WallMs());
  }
  {  // side by side: the bounded check of the same segments
    PathReport ref;
    std::size_t k = 0;
    int configs_b = 0;
    sw.Restart();
    for (const MotionSegment& seg : plan.segments) {
      if (seg.trajectory.size() == 0) continue;
      const bool free_b = rt.bounded->CheckSampledPath(seg.trajectory.q, &ref).ok();
      configs_b += ref.num_configurations_checked;
      const bool free_d = seg_results_[k++][0] == 1;
      dense_only_ += !free_d && free_b ? 1 : 0;
      bounded_only_ += free_d && !free_b ? 1 : 0;
    }
    bounded_ms_.push_back(sw.WallMs());
    bounded_configs_.push_back(configs_b);
  }
  if (!executed_free) {  // a planner bug: every segment was checked; say so, go on
    ++plans_failing_check_;
    std::fprintf(stderr, "pathformer_bench: trajectory %s: a returned plan's timed trajectory collides\n", id.c_str());
  }
  std::vector<Vector6d> q_path;
  for (const MotionSegment& seg : plan.segments) {
    for (std::size_t k = q_path.empty() ? 0 : 1; k < seg.q.size(); ++k) q_path.push_back(seg.q[k]);
  }
  polyline_collides_ += checker->CheckPath(q_path).ok() ? 0 : 1;
}

Json PlanCollisionCheck::ToJson() const {
  return {{"plans", check_ms_.size()},
          {"source", "CheckSampledPath over each successful plan's timed samples (what is executed)"},
          {"check_path_ms", Summary(check_ms_)},
          {"configurations_checked", Summary(check_configs_)},
          {"without_slices",
           {{"source", "the same checks with CollisionChecker::Config::octree_slices off (the "
                       "AABB broad phase alone), side by side"},
            {"check_path_ms", Summary(check_unsliced_ms_)},
            {"segments_with_a_different_result", check_unsliced_mismatch_}}},
          {"bounded",
           {{"source", "the same segments with BoundedPathChecker (MotionPlanner::Config::bounded_collision_check): "
                       "the whole polyline through the samples certified by the swept-motion bound"},
            {"check_path_ms", Summary(bounded_ms_)},
            {"configurations_checked", Summary(bounded_configs_)},
            {"segments_dense_collides_bounded_free", dense_only_},
            {"segments_bounded_flags_dense_free", bounded_only_}}},
          {"returned_plans_in_collision", plans_failing_check_},
          {"returned_plans_whose_waypoint_polyline_touches", polyline_collides_}};
}

}  // namespace pathformer::bench
