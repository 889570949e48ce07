# pathformer_calibrate: hand-eye calibration (board image, solve from a views file, collect through
# the daemon). A thin main over pathformer_core's calibration units.
# collect talks to the daemon over LCM with the daemon's own bus and codecs (pathformer_rt_units).
add_executable(pathformer_calibrate pathformer_calibrate.cc calibrate_collect.cc)
target_link_libraries(pathformer_calibrate PRIVATE pathformer_core pathformer_rt_units yaml-cpp)
install(TARGETS pathformer_calibrate RUNTIME DESTINATION bin)

# The twin test: a ChArUco board rendered in MuJoCo in both set-ups, solved, compared with the
# twin's camera pose (docs/calibration.md). Needs the venv's MuJoCo with offscreen GL (EGL).
if(PATHFORMER_BUILD_TESTS AND PATHFORMER_PYTHON)
  add_test(NAME calibration_twin
           COMMAND sh ${PROJECT_SOURCE_DIR}/tests/calibration/twin_calibration.sh
                   $<TARGET_FILE:pathformer_calibrate> ${PATHFORMER_PYTHON} ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/calibration_twin)
  set_tests_properties(calibration_twin PROPERTIES TIMEOUT 300)  # four rendered sets: 96 s at load 8
endif()

# collect's input edge (no daemon needed: in-process LCM).
if(PATHFORMER_BUILD_TESTS)
  add_test(NAME calibration_collect_cli
           COMMAND sh ${PROJECT_SOURCE_DIR}/tests/calibration/collect_cli.sh $<TARGET_FILE:pathformer_calibrate>
                   ${CMAKE_CURRENT_BINARY_DIR}/calibration_collect_cli $<TARGET_FILE:pathformer_keys>)
  set_tests_properties(calibration_collect_cli PROPERTIES TIMEOUT 60)
endif()
