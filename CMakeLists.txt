cmake_minimum_required(VERSION 3.22)
project(pathformer VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cpp/cmake)

option(PATHFORMER_BUILD_TESTS "Build the gtest suites" ON)
set(PATHFORMER_SANITIZE "" CACHE STRING "Sanitizers for a CI build of the tests, e.g. address,undefined")
set(PATHFORMER_PYTHON "" CACHE FILEPATH "Python of the project venv (tests that call the Python side)")
set(ONNXRUNTIME_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/third_party/onnxruntime" CACHE PATH "ONNX Runtime prefix")

if(PATHFORMER_SANITIZE)
  add_compile_options(-fsanitize=${PATHFORMER_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${PATHFORMER_SANITIZE})
endif()
add_compile_options(-Wall -Wextra)

# Single sources of truth shared with Python.
set(PATHFORMER_URDF "${CMAKE_CURRENT_SOURCE_DIR}/models/robots/lite6.urdf")
set(PATHFORMER_MODEL "${CMAKE_CURRENT_SOURCE_DIR}/models/pathformer.onnx")

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(orocos_kdl REQUIRED)
find_package(urdfdom REQUIRED)
find_package(fcl REQUIRED)
find_package(octomap REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(yaml-cpp REQUIRED)
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
find_package(OnnxRuntime REQUIRED)
find_package(ompl REQUIRED)
# omplConfig.cmake also lists Boost's unversioned .so names, which only the -dev packages provide
# (not installed on the target); libompl.so records its own dependencies, so link it alone.
find_library(PATHFORMER_OMPL_LIBRARY NAMES ompl PATHS ${OMPL_LIBRARY_DIRS} NO_DEFAULT_PATH REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN lcm-gen REQUIRED)
# The ONNX Runtime library directory goes into the rpath of everything we build.
set(CMAKE_BUILD_RPATH "${OnnxRuntime_LIBRARY_DIR}")
set(CMAKE_INSTALL_RPATH "${OnnxRuntime_LIBRARY_DIR};${CMAKE_INSTALL_PREFIX}/lib")

add_subdirectory(cpp)

if(PATHFORMER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

install(DIRECTORY models/ DESTINATION share/pathformer/models)

# LCM message types (proto_lcm/*.lcm), generated with lcm-gen at build time.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/proto_lcm/CMakeLists.txt)
  add_subdirectory(proto_lcm)
endif()

# The LCM daemon and command tools (thin wrappers over pathformer_core).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps/rt/CMakeLists.txt)
  add_subdirectory(cpp/apps/rt)
endif()

# The benchmark binary (prints one JSON object).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps/bench/CMakeLists.txt)
  add_subdirectory(cpp/apps/bench)
endif()
