# Integration tests: the twin, pathformer_rt and pathformer_cmd as real processes over real LCM,
# inside a private network namespace (netns_run.sh; needs root or CAP_SYS_ADMIN, and the venv).
if(NOT PATHFORMER_PYTHON)
  message(STATUS "integration tests: skipped (PATHFORMER_PYTHON not set)")
  return()
endif()
set(_driver ${CMAKE_CURRENT_SOURCE_DIR}/driver.py)
set(_common --bin-dir $<TARGET_FILE_DIR:pathformer_rt> --lcm-py ${CMAKE_BINARY_DIR}/generated/python
            --out ${CMAKE_CURRENT_BINARY_DIR})
foreach(suite reach pickplace faults events freshness crash security calibcollect)
  add_test(NAME integration_${suite}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns_run.sh ${PATHFORMER_PYTHON} ${_driver} --suite ${suite} ${_common})
  set_tests_properties(integration_${suite} PROPERTIES TIMEOUT 400 LABELS integration RUN_SERIAL TRUE)
endforeach()

# The CI-length soak (soak.py; `make soak` runs it for an hour): the same invariants, 75 s of mixed
# traffic. Its RSS / fd tolerance is 25 %, not the hour's 5 %: 25 s after the start the daemon's
# occupancy map and ONNX Runtime's arenas are still filling (measured: about +6 % RSS over the next
# 60 s of a short run on a loaded host, flat over an hour), so 5 % would fail on warm-up, not on a
# leak; a per-request leak of any size still shows (75 s carry > 60 requests and > 400 bad messages).
add_test(NAME integration_soak
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns_run.sh ${PATHFORMER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/soak.py
                 --duration 75 --warmup 25 --growth-tolerance 0.25 ${_common})
set_tests_properties(integration_soak PROPERTIES TIMEOUT 400 LABELS integration RUN_SERIAL TRUE)

# The real cell's software through the vendors' SDKs (driver_real.py): pathformer-xarm over
# xarm-python-sdk against the controller stand-in, pathformer-camera over pyrealsense2. The camera
# replay and the dry run are short and run with `make test`; the fault suite (its reaction times
# are load-sensitive on a shared machine) and the 20-reach and 10-task suites run with
# `make real-cell` (label real_cell_long).
set(_driver_real ${CMAKE_CURRENT_SOURCE_DIR}/driver_real.py)
foreach(suite real_faults real_camera_replay real_dry_run real_reach real_pickplace)
  add_test(NAME integration_${suite}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns_run.sh ${PATHFORMER_PYTHON} ${_driver_real} --suite ${suite} ${_common})
  if(suite MATCHES "real_reach|real_pickplace|real_faults")
    set(_labels "integration;real_cell_long")
  else()
    set(_labels integration)
  endif()
  set_tests_properties(integration_${suite} PROPERTIES TIMEOUT 900 LABELS "${_labels}" RUN_SERIAL TRUE)
endforeach()

# The operator view in headless Chromium (playwright): view_driver.py. Label browser, run with
# `make view-test`, not `make test`: its checks wait on events (no timing races), but on a loaded
# 2-core host a software-WebGL page takes minutes to load and the twin's joint states trip the
# daemon's watchdog, so a run takes minutes (docs/operator-view.md).
add_test(NAME integration_view COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns_run.sh ${PATHFORMER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/view_driver.py ${_common})
set_tests_properties(integration_view PROPERTIES TIMEOUT 900 LABELS "integration;browser" RUN_SERIAL TRUE)

# A short `pathformer trials` run (two D2 reaches, one D3 instruction; the full suites run with
# `make trials`). The CLI makes its own network namespace, so this test is not wrapped in one.
add_test(NAME integration_trials
         COMMAND ${PATHFORMER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/trials_smoke.py ${_common})
set_tests_properties(integration_trials PROPERTIES TIMEOUT 400 LABELS integration RUN_SERIAL TRUE)
