find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per tests/cpp/<area>/<unit>_test.cc, mirroring cpp/src/<area>/<unit>.cc.
function(pathformer_add_test source)
  get_filename_component(unit ${source} NAME_WE)
  get_filename_component(area_dir ${source} DIRECTORY)
  get_filename_component(area ${area_dir} NAME)
  set(target ${area}_${unit})
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE pathformer_core GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${target} PRIVATE
    PATHFORMER_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    PATHFORMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PATHFORMER_PYTHON="${PATHFORMER_PYTHON}")
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

file(GLOB_RECURSE PATHFORMER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/*_test.cc)
foreach(src ${PATHFORMER_TEST_SOURCES})
  pathformer_add_test(${src})
endforeach()

# pathformer_eval's command line (tests/cli): refusals of bad flags, and the beam options in effect.
if(TARGET pathformer_eval AND PATHFORMER_PYTHON)
  add_test(NAME cli_pathformer_eval_args
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/pathformer_eval_args.sh $<TARGET_FILE:pathformer_eval>
                   ${PATHFORMER_PYTHON} ${PROJECT_SOURCE_DIR})
  set_tests_properties(cli_pathformer_eval_args PROPERTIES TIMEOUT 300)
endif()
