# pathformer_core: the pure C++17 library (no LCM, no threads). One concept per header/source pair:
# cpp/include/pathformer/<area>/<unit>.h + cpp/src/<area>/<unit>.cc, picked up by the glob below.
file(GLOB_RECURSE PATHFORMER_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(pathformer_core ${PATHFORMER_CORE_SOURCES})
target_include_directories(pathformer_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_include_directories(pathformer_core SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS} ${orocos_kdl_INCLUDE_DIRS}
  ${urdfdom_INCLUDE_DIRS} ${OMPL_INCLUDE_DIRS})
target_link_libraries(pathformer_core PUBLIC
  Eigen3::Eigen nlohmann_json::nlohmann_json
  ${orocos_kdl_LIBRARIES} ${urdfdom_LIBRARIES} fcl ${OCTOMAP_LIBRARIES}
  opencv_core opencv_imgproc yaml-cpp OnnxRuntime::OnnxRuntime ${PATHFORMER_OMPL_LIBRARY})
target_compile_definitions(pathformer_core PUBLIC
  PATHFORMER_DEFAULT_URDF="${PATHFORMER_URDF}")

# The lattice: python_train/pathformer/lattice.json is its one definition (Python package data).
# It is compiled into pathformer/lattice/lattice_default.h; configure re-runs when it changes.
set(PATHFORMER_LATTICE_JSON "${PROJECT_SOURCE_DIR}/python_train/pathformer/lattice.json")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${PATHFORMER_LATTICE_JSON}")
file(READ "${PATHFORMER_LATTICE_JSON}" _lattice_json)
string(JSON PF_LATTICE_RES GET "${_lattice_json}" resolution_m)
foreach(_k x_min x_max y_min y_max z_min z_max)
  string(TOUPPER "${_k}" _K)
  string(JSON PF_LATTICE_${_K} GET "${_lattice_json}" ${_k})
endforeach()
string(JSON PF_LATTICE_NUM_MOVES LENGTH "${_lattice_json}" moves)
set(PF_LATTICE_MOVES "")
math(EXPR _last "${PF_LATTICE_NUM_MOVES} - 1")
foreach(_i RANGE ${_last})
  string(JSON _m0 GET "${_lattice_json}" moves ${_i} 0)
  string(JSON _m1 GET "${_lattice_json}" moves ${_i} 1)
  string(JSON _m2 GET "${_lattice_json}" moves ${_i} 2)
  if(_i GREATER 0)
    string(APPEND PF_LATTICE_MOVES ", ")
  endif()
  string(APPEND PF_LATTICE_MOVES "{${_m0}, ${_m1}, ${_m2}}")
endforeach()
set(PATHFORMER_GENERATED_INCLUDE "${CMAKE_CURRENT_BINARY_DIR}/generated/include")
configure_file(cmake/lattice_default.h.in
               "${PATHFORMER_GENERATED_INCLUDE}/pathformer/lattice/lattice_default.h" @ONLY)
# The object classes: python_train/pathformer/objects.json is their one definition (Python package
# data, read by pathformer.scenes); compiled in as text for perception/object_catalogue.
set(PATHFORMER_OBJECTS_JSON "${PROJECT_SOURCE_DIR}/python_train/pathformer/objects.json")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${PATHFORMER_OBJECTS_JSON}")
file(READ "${PATHFORMER_OBJECTS_JSON}" PF_OBJECTS_JSON)
configure_file(cmake/object_catalogue_default.h.in
               "${PATHFORMER_GENERATED_INCLUDE}/pathformer/perception/object_catalogue_default.h" @ONLY)
target_include_directories(pathformer_core PUBLIC $<BUILD_INTERFACE:${PATHFORMER_GENERATED_INCLUDE}>)
install(DIRECTORY "${PATHFORMER_GENERATED_INCLUDE}/" DESTINATION include)

install(TARGETS pathformer_core ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
install(DIRECTORY include/ DESTINATION include)

# zlib: the evaluator's reader of deflate-compressed .npz corpus archives (planning/eval_corpus).
find_package(ZLIB REQUIRED)
target_link_libraries(pathformer_core PRIVATE ZLIB::ZLIB)
# OpenSSL's libcrypto: HMAC-SHA256 of authenticated commands (security/message_auth).
target_link_libraries(pathformer_core PRIVATE OpenSSL::Crypto)

# Embedded policy model: the bytes of models/pathformer.onnx (PATHFORMER_MODEL) are linked into
# pathformer_core (pathformer::EmbeddedModelBytes(), policy/embedded_model.h) through an .incbin in
# a generated source. OBJECT_DEPENDS recompiles it when the model file changes; while no trained
# model exists the tiny test model stands in, and configure re-runs when models/ changes.
if(EXISTS "${PATHFORMER_MODEL}")
  set(PATHFORMER_EMBEDDED_MODEL "${PATHFORMER_MODEL}")
else()
  set(PATHFORMER_EMBEDDED_MODEL "${PROJECT_SOURCE_DIR}/tests/data/tiny_model.onnx")
  message(WARNING "${PATHFORMER_MODEL} does not exist: embedding the tiny test model "
                  "${PATHFORMER_EMBEDDED_MODEL} instead (run `pathformer export` to ship a real one)")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/models")
endif()
set(PATHFORMER_EMBEDDED_SOURCE "${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_model.cc")
configure_file(cmake/embedded_model.cc.in "${PATHFORMER_EMBEDDED_SOURCE}" @ONLY)
set_source_files_properties("${PATHFORMER_EMBEDDED_SOURCE}" PROPERTIES
  OBJECT_DEPENDS "${PATHFORMER_EMBEDDED_MODEL}")
target_sources(pathformer_core PRIVATE "${PATHFORMER_EMBEDDED_SOURCE}")

# Thin mains over the core.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/apps/pathformer_eval.cc)
  add_executable(pathformer_eval apps/pathformer_eval.cc)
  target_link_libraries(pathformer_eval PRIVATE pathformer_core)
  install(TARGETS pathformer_eval RUNTIME DESTINATION bin)
endif()
