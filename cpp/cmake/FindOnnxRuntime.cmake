# FindOnnxRuntime: ONNX Runtime's C/C++ API.
# Looks in ONNXRUNTIME_ROOT (the project's third_party/onnxruntime prefix written by
# .ci/setup_onnxruntime.sh) first, then the system (pkg-config libonnxruntime, /usr).
# Defines the imported target OnnxRuntime::OnnxRuntime and OnnxRuntime_LIBRARY_DIR.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(PC_ORT QUIET libonnxruntime)
endif()
find_path(OnnxRuntime_INCLUDE_DIR onnxruntime_cxx_api.h
  HINTS ${ONNXRUNTIME_ROOT}/include ${PC_ORT_INCLUDE_DIRS}
  PATH_SUFFIXES onnxruntime onnxruntime/core/session)
find_library(OnnxRuntime_LIBRARY NAMES onnxruntime
  HINTS ${ONNXRUNTIME_ROOT}/lib ${PC_ORT_LIBRARY_DIRS})
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(OnnxRuntime REQUIRED_VARS OnnxRuntime_LIBRARY OnnxRuntime_INCLUDE_DIR)
if(OnnxRuntime_FOUND AND NOT TARGET OnnxRuntime::OnnxRuntime)
  add_library(OnnxRuntime::OnnxRuntime SHARED IMPORTED)
  set_target_properties(OnnxRuntime::OnnxRuntime PROPERTIES
    IMPORTED_LOCATION "${OnnxRuntime_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${OnnxRuntime_INCLUDE_DIR}")
  get_filename_component(OnnxRuntime_LIBRARY_DIR "${OnnxRuntime_LIBRARY}" DIRECTORY)
endif()
