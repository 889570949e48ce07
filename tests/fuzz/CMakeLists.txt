# libFuzzer targets (tests/fuzz, docs/fuzzing.md). Configured only with -DPATHFORMER_FUZZ=ON in a
# build directory of its own, with clang (Debian clang-14):
#   cmake -S . -B build-fuzz -DPATHFORMER_FUZZ=ON -DPATHFORMER_BUILD_TESTS=OFF \
#         -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14
#   cmake --build build-fuzz --target fuzz_all
# Only the sources under test are compiled (with coverage instrumentation, ASan and UBSan), not the
# whole of pathformer_core: a fuzz build takes minutes, and a finding points at the unit itself.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PATHFORMER_FUZZ needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++-14): libFuzzer is part of it")
endif()

set(PF_FUZZ_COMPILE -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=all)
set(PF_FUZZ_LINK -fsanitize=fuzzer,address,undefined)
set(PF_SRC ${PROJECT_SOURCE_DIR}/cpp)

add_library(pathformer_fuzz_units STATIC
  ${PF_SRC}/src/common/status.cc
  ${PF_SRC}/src/lattice/lattice_spec.cc
  ${PF_SRC}/src/io/messages.cc
  ${PF_SRC}/lcm_io/lcm_codecs.cc
  ${PF_SRC}/apps/rt/rt_config.cc
  ${PF_SRC}/src/perception/extrinsics.cc
  ${PF_SRC}/src/perception/depth_frame.cc
  ${PF_SRC}/src/kinematics/robot_model.cc
  ${PF_SRC}/src/tasks/instruction.cc
  ${PF_SRC}/src/tasks/vocabulary.cc
  ${PF_SRC}/src/tasks/grounding.cc
  ${PF_SRC}/src/policy/model_metadata.cc)
target_compile_options(pathformer_fuzz_units PUBLIC ${PF_FUZZ_COMPILE})
target_include_directories(pathformer_fuzz_units PUBLIC ${PF_SRC}/include ${PF_SRC}/apps/rt
  ${CMAKE_BINARY_DIR}/cpp/generated/include)  # lattice_default.h, scene_labels.h (cpp/CMakeLists.txt)
target_include_directories(pathformer_fuzz_units SYSTEM PUBLIC ${orocos_kdl_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})
target_link_libraries(pathformer_fuzz_units PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json yaml-cpp
  ${orocos_kdl_LIBRARIES} ${urdfdom_LIBRARIES} pathformer_lcm_types)
add_dependencies(pathformer_fuzz_units pathformer_lcm_gen)

add_custom_target(fuzz_all)
set(PATHFORMER_FUZZERS "" CACHE INTERNAL "")
function(pathformer_fuzzer name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE pathformer_fuzz_units)
  target_link_options(${name} PRIVATE ${PF_FUZZ_LINK})
  target_compile_definitions(${name} PRIVATE ${ARGN})
  add_dependencies(fuzz_all ${name})
endfunction()

# One codec target per top-level LCM message: generated type -> plain struct of messages.h.
foreach(pair joint_state_t:JointState joint_command_t:JointCommand task_request_t:TaskRequest
             depth_frame_t:DepthFrame detections_t:Detections plan_t:Plan status_t:DaemonStatus
             estop_t:EStop)
  string(REPLACE ":" ";" pair "${pair}")
  list(GET pair 0 lcm_type)
  list(GET pair 1 plain_type)
  pathformer_fuzzer(fuzz_lcm_${lcm_type} fuzz_lcm_codec.cc PF_LCM_TYPE=${lcm_type} PF_PLAIN_TYPE=${plain_type})
endforeach()
pathformer_fuzzer(fuzz_validators fuzz_validators.cc)
pathformer_fuzzer(fuzz_rt_config fuzz_rt_config.cc)
pathformer_fuzzer(fuzz_extrinsics fuzz_extrinsics.cc)
pathformer_fuzzer(fuzz_urdf fuzz_urdf.cc)
pathformer_fuzzer(fuzz_instruction fuzz_instruction.cc)
pathformer_fuzzer(fuzz_model_metadata fuzz_model_metadata.cc)
# Writes the LCM seed corpora (tests/fuzz/corpus/fuzz_lcm_*) from valid plain messages.
add_executable(fuzz_make_lcm_seeds make_lcm_seeds.cc)
target_link_libraries(fuzz_make_lcm_seeds PRIVATE pathformer_fuzz_units)
target_link_options(fuzz_make_lcm_seeds PRIVATE -fsanitize=address,undefined)
