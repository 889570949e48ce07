# pathformer_rt (daemon) and pathformer_cmd (client): the only LCM-aware executables. The daemon's
# units live here (they are threads, timers and bus plumbing over pathformer_core).
add_library(pathformer_rt_units STATIC
  lcm_bus.cc rt_config.cc wire.cc journal.cc command_gate.cc rt_daemon.cc rt_daemon_receive.cc
  rt_daemon_perception.cc rt_daemon_safety.cc rt_daemon_planning.cc rt_daemon_execution.cc rt_daemon_grasp.cc rt_daemon_request.cc)
target_include_directories(pathformer_rt_units PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pathformer_rt_units PUBLIC pathformer_lcm_io pathformer_core yaml-cpp nlohmann_json::nlohmann_json PkgConfig::LCM)
find_package(Threads REQUIRED)
target_link_libraries(pathformer_rt_units PUBLIC Threads::Threads)
target_compile_definitions(pathformer_rt_units PUBLIC PATHFORMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(pathformer_rt pathformer_rt.cc)
target_link_libraries(pathformer_rt PRIVATE pathformer_rt_units)
add_executable(pathformer_cmd pathformer_cmd.cc)
target_link_libraries(pathformer_cmd PRIVATE pathformer_rt_units)
add_executable(pathformer_keys pathformer_keys.cc)
target_link_libraries(pathformer_keys PRIVATE pathformer_rt_units)
install(TARGETS pathformer_rt pathformer_cmd pathformer_keys RUNTIME DESTINATION bin)

# Integration tests: real processes over real LCM in a private network namespace.
if(PATHFORMER_BUILD_TESTS AND EXISTS ${PROJECT_SOURCE_DIR}/tests/integration/CMakeLists.txt)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/integration ${CMAKE_BINARY_DIR}/tests/integration)
endif()

# The configuration edge: shipped file, dump, bad values refused (not a timing test).
if(PATHFORMER_BUILD_TESTS)
  add_test(NAME rt_config_smoke
           COMMAND ${CMAKE_COMMAND} -DRT=$<TARGET_FILE:pathformer_rt> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/rt_config_smoke
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/rt_config_smoke.cmake)
  set_tests_properties(rt_config_smoke PROPERTIES TIMEOUT 120)
  # config/lcm_channels.yaml through both of its readers (this loader and pathformer.sim.config):
  # the same channel names and LCM types, each a struct of proto_lcm/.
  if(PATHFORMER_PYTHON)
    add_test(NAME channel_types_agree
             COMMAND ${PATHFORMER_PYTHON} ${PROJECT_SOURCE_DIR}/tests/cli/channel_types_agree.py $<TARGET_FILE:pathformer_rt>)
    set_tests_properties(channel_types_agree PROPERTIES TIMEOUT 120
                         ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python_train")
  endif()
  # The extrinsics file's refusals at start (missing, malformed, another camera).
  add_test(NAME rt_extrinsics_smoke
           COMMAND ${CMAKE_COMMAND} -DRT=$<TARGET_FILE:pathformer_rt> -DWORK=${CMAKE_CURRENT_BINARY_DIR}/rt_extrinsics_smoke
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/rt_extrinsics_smoke.cmake)
  set_tests_properties(rt_extrinsics_smoke PROPERTIES TIMEOUT 180)
endif()

# Unit tests of the daemon's own units (tests/rt/<unit>_test.cc).
if(PATHFORMER_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB _rt_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/rt/*_test.cc)
  foreach(src ${_rt_tests})
    get_filename_component(unit ${src} NAME_WE)
    add_executable(rt_${unit} ${src})
    target_link_libraries(rt_${unit} PRIVATE pathformer_rt_units GTest::gtest GTest::gtest_main)
    gtest_discover_tests(rt_${unit} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
  endforeach()
endif()
