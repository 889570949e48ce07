# pathformer_core: the pure C++17 library (no LCM, no threads). One concept per header/source pair:
# cpp/include/pathformer/<area>/<unit>.h + cpp/src/<area>/<unit>.cc, picked up by the glob below.
file(GLOB_RECURSE PATHFORMER_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(pathformer_core ${PATHFORMER_CORE_SOURCES})
target_include_directories(pathformer_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_include_directories(pathformer_core SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS} ${orocos_kdl_INCLUDE_DIRS}
  ${urdfdom_INCLUDE_DIRS})
target_link_libraries(pathformer_core PUBLIC
  Eigen3::Eigen nlohmann_json::nlohmann_json
  ${orocos_kdl_LIBRARIES} ${urdfdom_LIBRARIES} fcl ${OCTOMAP_LIBRARIES}
  opencv_core opencv_imgproc yaml-cpp OnnxRuntime::OnnxRuntime)
target_compile_definitions(pathformer_core PUBLIC
  PATHFORMER_DEFAULT_URDF="${PATHFORMER_URDF}")

install(TARGETS pathformer_core ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
install(DIRECTORY include/ DESTINATION include)
