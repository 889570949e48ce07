# Integration tests: the twin, pathformer_rt and pathformer_cmd as real processes over real LCM,
# inside a private network namespace (netns_run.sh; needs root or CAP_SYS_ADMIN, and the venv).
if(NOT PATHFORMER_PYTHON)
  message(STATUS "integration tests: skipped (PATHFORMER_PYTHON not set)")
  return()
endif()
set(_driver ${CMAKE_CURRENT_SOURCE_DIR}/driver.py)
set(_common --bin-dir $<TARGET_FILE_DIR:pathformer_rt> --lcm-py ${CMAKE_BINARY_DIR}/generated/python
            --out ${CMAKE_CURRENT_BINARY_DIR})
foreach(suite reach pickplace faults events freshness crash security)
  add_test(NAME integration_${suite}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns_run.sh ${PATHFORMER_PYTHON} ${_driver} --suite ${suite} ${_common})
  set_tests_properties(integration_${suite} PROPERTIES TIMEOUT 400 LABELS integration RUN_SERIAL TRUE)
endforeach()
# The operator view in headless Chromium (playwright): view_driver.py.
add_test(NAME integration_view COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns_run.sh ${PATHFORMER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/view_driver.py ${_common})
set_tests_properties(integration_view PROPERTIES TIMEOUT 300 LABELS integration RUN_SERIAL TRUE)
