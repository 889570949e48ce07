# Smoke test of pathformer_bench (ctest -R bench_smoke): flag validation, then a --quick run whose
# stdout must be exactly one JSON object with the expected keys. Not a timing test.
#   cmake -DBENCH=<pathformer_bench> -DPYTHON=<venv python> -P bench_smoke.cmake
cmake_minimum_required(VERSION 3.22)
foreach(v BENCH PYTHON)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "bench_smoke.cmake: -D${v}=... is required")
  endif()
endforeach()

# Bad input: a clear message on stderr and a non-zero exit, nothing on stdout.
set(bad_cases
  "--requests|0" "--requests|abc" "--n|-3" "--frames" "--bogus" "--corpus|/nonexistent/dir"
  "--corpus|x|--n|5" "--ompl-time-limit|0" "--model|/nonexistent.onnx|--quick" "--cpu|100000" "--beam|0" "--beam|65" "--beam|5x")
foreach(case IN LISTS bad_cases)
  string(REPLACE "|" ";" argv "${case}")
  execute_process(COMMAND ${BENCH} ${argv} --python ${PYTHON}
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 120)
  if(rc EQUAL 0)
    message(FATAL_ERROR "pathformer_bench ${argv}: exit 0 on bad input")
  endif()
  if(NOT err MATCHES "error: ")
    message(FATAL_ERROR "pathformer_bench ${argv}: no error message on stderr (got '${err}')")
  endif()
  if(NOT out STREQUAL "")
    message(FATAL_ERROR "pathformer_bench ${argv}: printed to stdout on bad input: '${out}'")
  endif()
endforeach()

execute_process(COMMAND ${BENCH} --quick --python ${PYTHON}
  RESULT_VARIABLE rc OUTPUT_VARIABLE json ERROR_VARIABLE err TIMEOUT 280)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "pathformer_bench --quick failed (${rc}):\n${err}")
endif()
string(JSON type ERROR_VARIABLE jerr TYPE "${json}")
if(jerr OR NOT type STREQUAL "OBJECT")
  message(FATAL_ERROR "pathformer_bench --quick did not print one JSON object (${jerr}):\n${json}")
endif()

# Paths (space-separated keys) that must exist, and must be numbers where marked with '#'.
set(expected
  "machine pinned_cpu#" "machine loadavg_start" "model source" "workload requests#"
  "decode greedy trajectory_ms all p50#" "decode greedy trajectory_ms short n#"
  "decode greedy trajectory_ms long n#" "decode greedy step_ms all p99#"
  "decode beam5 trajectory_ms all p99#" "decode beam5 step_ms all p50#"
  "decode beam5_rollout trajectory_ms all p50#" "decode beam5_rollout rollout_calls_per_request#"
  "decode beam5_rollout leg_restarts#" "decode beam5_rollout paths_identical_to_one_move_rollouts#"
  "decode beam5_rollout_one_move_per_call trajectory_ms all p50#"
  "decode beam5_rollout_shared_rows trajectory_ms all p50#"
  "decode ort_options default_all_optimisations call_ms_1_token p50#"
  "decode ort_options no_optimisations call_ms_17_tokens p50#"
  "decode kv_cache greedy_60_step_decode_ms_p50#" "decode kv_cache batch1 step_ms_t10 p50#"
  "decode kv_cache batch1 step_ms_t100 p50#" "decode kv_cache batch1 t100_over_t10_p50#"
  "ik success_rate#" "ik ms_per_waypoint p50#" "ik ms_per_waypoint p99#"
  "collision check_path_ms" "full_plan success_rate#" "full_plan beam_retry rate#" "full_plan ms p50#" "full_plan ms p99#"
  "perception 640x480 integrate_mean_ms#" "perception 1280x720 integrate_mean_ms#"
  "peers astar success_rate#" "peers astar ms p50#" "peers astar greedy_decode_p50_over_astar_p50#"
  "peers ompl_rrtconnect success_rate#" "peers ompl_rrtconnect ms"
  "peers ompl_rrtconnect ours_over_ompl_p50" "peers ompl_rrtconnect ours_full_plan_success_rate#"
  "peers ompl_rrtconnect simplified simplify_ms n#" "peers ompl_rrtconnect breakdown_ms_side_by_side ours decode n#"
  "peers ompl_rrtconnect breakdown_ms_side_by_side ompl rrtconnect n#" "peers path_quality requests#"
  "peers path_quality ours tcp_length_m n#" "peers path_quality ompl_simplified max_jerk_rad_s3 n#"
  "peers cost_growth by_path_length" "peers cost_growth by_clutter" "full_plan local_repairs_successful n#"
  "auth sign_overhead_us p50#" "auth verify_overhead_us p50#" "auth verify_rejected#"
  "decode beam_width#" "decode wide_beam trajectory_cpu_ms_50_to_70_moves" "decode wide_beam_frontier 0 beam_width#"
  "decode wide_beam_one_token_per_call steps_mean#" "wall_s#")
foreach(entry IN LISTS expected)
  set(want_number FALSE)
  if(entry MATCHES "#$")
    set(want_number TRUE)
    string(REGEX REPLACE "#$" "" entry "${entry}")
  endif()
  string(REPLACE " " ";" keys "${entry}")
  string(JSON type ERROR_VARIABLE jerr TYPE "${json}" ${keys})
  if(jerr)
    message(FATAL_ERROR "pathformer_bench --quick: missing '${entry}' (${jerr}):\n${json}")
  endif()
  if(want_number AND NOT type STREQUAL "NUMBER")
    message(FATAL_ERROR "pathformer_bench --quick: '${entry}' is ${type}, not a number:\n${json}")
  endif()
endforeach()
string(JSON requests GET "${json}" workload requests)
if(NOT requests EQUAL 5)
  message(FATAL_ERROR "pathformer_bench --quick benchmarked ${requests} requests, not 5")
endif()
# The wide beam returns its one-token reference's paths (the same width and pruning).
string(JSON wide_same GET "${json}" decode wide_beam paths_identical_to_one_token)
if(NOT wide_same EQUAL 5)
  message(FATAL_ERROR "pathformer_bench --quick: the wide beam equals its one-token reference on ${wide_same} / 5")
endif()
string(JSON width GET "${json}" decode beam_width)
if(NOT width EQUAL 5)
  message(FATAL_ERROR "pathformer_bench --quick: decode.beam_width ${width}, not the default 5")
endif()

# --beam B: the beam variants decode at width B (the model section reports the decoder's own width).
execute_process(COMMAND ${BENCH} --quick --beam 3 --python ${PYTHON}
  RESULT_VARIABLE rc OUTPUT_VARIABLE json3 ERROR_VARIABLE err TIMEOUT 280)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "pathformer_bench --quick --beam 3 failed (${rc}):\n${err}")
endif()
string(JSON width GET "${json3}" decode beam_width)
string(JSON decoder_width GET "${json3}" model beam)
if(NOT width EQUAL 3 OR NOT decoder_width EQUAL 3)
  message(FATAL_ERROR "pathformer_bench --quick --beam 3: beam_width ${width}, model.beam ${decoder_width}")
endif()
message(STATUS "pathformer_bench --quick: valid JSON with every expected key; --beam 3 decodes at width 3")
