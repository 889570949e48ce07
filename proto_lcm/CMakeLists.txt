# The LCM wire contract: proto_lcm/*.lcm (package pathformer_lcm), generated at BUILD time into
#   ${CMAKE_BINARY_DIR}/generated/cpp     C++ headers     -> INTERFACE target pathformer_lcm_types
#   ${CMAKE_BINARY_DIR}/generated/python  Python package  (PATHFORMER_LCM_PY may point here)
#   ${CMAKE_BINARY_DIR}/generated/java    Java + pathformer_lcm_types.jar for lcm-spy (when javac exists)
# plus pathformer_lcm_io: the codecs between those types and the plain structs of pathformer_core.
# pathformer_core itself never links LCM.

file(GLOB PATHFORMER_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
list(SORT PATHFORMER_LCM_FILES)
set(PATHFORMER_LCM_GEN_DIR ${CMAKE_BINARY_DIR}/generated)
set(_lcm_cpp_dir ${PATHFORMER_LCM_GEN_DIR}/cpp)
set(_lcm_py_dir ${PATHFORMER_LCM_GEN_DIR}/python)
set(_lcm_java_dir ${PATHFORMER_LCM_GEN_DIR}/java)

# One struct per .lcm file, named like the file: that gives the list of outputs.
set(_lcm_cpp_outputs)
set(_lcm_py_outputs ${_lcm_py_dir}/pathformer_lcm/__init__.py)
set(_lcm_java_sources)
foreach(lcm_file ${PATHFORMER_LCM_FILES})
  get_filename_component(type_name ${lcm_file} NAME_WE)
  list(APPEND _lcm_cpp_outputs ${_lcm_cpp_dir}/pathformer_lcm/${type_name}.hpp)
  list(APPEND _lcm_py_outputs ${_lcm_py_dir}/pathformer_lcm/${type_name}.py)
  list(APPEND _lcm_java_sources ${_lcm_java_dir}/pathformer_lcm/${type_name}.java)
endforeach()

# The output folders are wiped first so that a type removed from proto_lcm/ disappears from them.
add_custom_command(
  OUTPUT ${_lcm_cpp_outputs} ${_lcm_py_outputs}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${_lcm_cpp_dir}/pathformer_lcm ${_lcm_py_dir}/pathformer_lcm
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_lcm_cpp_dir} ${_lcm_py_dir}
  # c++11 mode: the constants become constexpr (inline in C++17), so they can be ODR-used.
  COMMAND ${LCM_GEN} --cpp --cpp-std=c++11 --cpp-hpath ${_lcm_cpp_dir}
                     --python --ppath ${_lcm_py_dir} ${PATHFORMER_LCM_FILES}
  # A string's length field must be >= 1 (harden_generated.cmake says why).
  COMMAND ${CMAKE_COMMAND} -DDIR=${_lcm_cpp_dir}/pathformer_lcm -P ${CMAKE_CURRENT_SOURCE_DIR}/harden_generated.cmake
  DEPENDS ${PATHFORMER_LCM_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/harden_generated.cmake
  COMMENT "lcm-gen: C++ and Python types of proto_lcm/*.lcm"
  VERBATIM)
add_custom_target(pathformer_lcm_gen ALL DEPENDS ${_lcm_cpp_outputs} ${_lcm_py_outputs})

add_library(pathformer_lcm_types INTERFACE)
target_include_directories(pathformer_lcm_types SYSTEM INTERFACE $<BUILD_INTERFACE:${_lcm_cpp_dir}>)
target_link_libraries(pathformer_lcm_types INTERFACE PkgConfig::LCM)
add_dependencies(pathformer_lcm_types pathformer_lcm_gen)

# Java, for lcm-spy: optional, built when a JDK is present (default-jdk-headless + liblcm-java).
find_package(Java QUIET COMPONENTS Development)
find_file(PATHFORMER_LCM_JAR lcm.jar PATHS /usr/share/java /usr/local/share/java NO_DEFAULT_PATH)
if(Java_JAVAC_EXECUTABLE AND Java_JAR_EXECUTABLE AND PATHFORMER_LCM_JAR)
  set(_lcm_jar ${_lcm_java_dir}/pathformer_lcm_types.jar)
  add_custom_command(
    OUTPUT ${_lcm_jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${_lcm_java_dir}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_lcm_java_dir}/classes
    COMMAND ${LCM_GEN} --java --jpath ${_lcm_java_dir} ${PATHFORMER_LCM_FILES}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -encoding UTF-8 -cp ${PATHFORMER_LCM_JAR}
            -d ${_lcm_java_dir}/classes ${_lcm_java_sources}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${_lcm_jar} -C ${_lcm_java_dir}/classes .
    DEPENDS ${PATHFORMER_LCM_FILES}
    COMMENT "lcm-gen + javac: pathformer_lcm_types.jar (for lcm-spy)"
    VERBATIM)
  add_custom_target(pathformer_lcm_java ALL DEPENDS ${_lcm_jar})
  message(STATUS "LCM Java types: ${_lcm_jar} (CLASSPATH for lcm-spy)")
else()
  message(STATUS "LCM Java types: skipped (no javac/jar or no lcm.jar); lcm-spy will not decode pathformer_lcm")
endif()

# Codecs generated <-> plain structs (sources outside cpp/src/ so that pathformer_core's glob
# does not pick them up).
file(GLOB PATHFORMER_LCM_IO_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/lcm_io/*.cc)
add_library(pathformer_lcm_io ${PATHFORMER_LCM_IO_SOURCES})
target_link_libraries(pathformer_lcm_io PUBLIC pathformer_core pathformer_lcm_types PkgConfig::LCM)
add_dependencies(pathformer_lcm_io pathformer_lcm_gen)  # explicit: headers exist before any compile

if(PATHFORMER_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB PATHFORMER_LCM_IO_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/lcm_io/*_test.cc)
  foreach(src ${PATHFORMER_LCM_IO_TESTS})
    get_filename_component(unit ${src} NAME_WE)
    set(target lcm_io_${unit})
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE pathformer_lcm_io GTest::gtest GTest::gtest_main)
    target_compile_definitions(${target} PRIVATE
      PATHFORMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      PATHFORMER_PYTHON="${PATHFORMER_PYTHON}"
      PATHFORMER_LCM_PY_DIR="${_lcm_py_dir}")
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
  endforeach()
endif()
