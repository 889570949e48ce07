# pathformer_bench: the one-core latency/success benchmark (prints one JSON object), with its peers
# (exact A* on the lattice, OMPL RRTConnect in joint space). Needs OMPL (Debian libompl-dev).
# OMPL is found at the top level (pathformer_core's joint-space fallback needs it too).
add_executable(pathformer_bench
  pathformer_bench.cc bench_args.cc bench_auth.cc bench_collision.cc bench_decode_samples.cc bench_decoders.cc
  bench_full_plan.cc bench_micro.cc bench_ort_options.cc bench_peers.cc bench_perception.cc bench_runtime.cc
  bench_selection.cc bench_quality.cc bench_stats.cc bench_workload.cc ompl_peer.cc)
target_include_directories(pathformer_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(pathformer_bench SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(pathformer_bench PRIVATE pathformer_core pathformer_lcm_io ${PATHFORMER_OMPL_LIBRARY})
target_compile_definitions(pathformer_bench PRIVATE
  PATHFORMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PATHFORMER_PYTHON="${PATHFORMER_PYTHON}"
  PATHFORMER_OMPL_VERSION="${OMPL_VERSION}")
install(TARGETS pathformer_bench RUNTIME DESTINATION bin)

# Smoke test: a tiny workload must print one valid JSON object with the expected keys (no
# timing assertions: the numbers depend on the machine). Needs the Python corpus generator.
if(PATHFORMER_BUILD_TESTS)
  if(PATHFORMER_PYTHON)
    add_test(NAME bench_smoke
      COMMAND ${CMAKE_COMMAND} -DBENCH=$<TARGET_FILE:pathformer_bench> -DPYTHON=${PATHFORMER_PYTHON}
              -P ${CMAKE_CURRENT_SOURCE_DIR}/bench_smoke.cmake)
    set_tests_properties(bench_smoke PROPERTIES TIMEOUT 300)
  else()
    message(STATUS "PATHFORMER_PYTHON not set: the pathformer_bench smoke test is not registered")
  endif()
  # The perception subcommand on the committed fixtures: one JSON object with the scores.
  add_test(NAME bench_perception_smoke
    COMMAND pathformer_bench perception --frames ${PROJECT_SOURCE_DIR}/tests/data/perception --repeat 2)
  set_tests_properties(bench_perception_smoke PROPERTIES TIMEOUT 120
    PASS_REGULAR_EXPRESSION "\"label_accuracy\".*\"time_per_frame\"")
endif()
