# The daemon's check of the camera extrinsics file (ctest -R rt_extrinsics_smoke): a file that is
# missing, malformed, eye-in-hand, without a camera serial or for another camera than the configured
# camera_serial is refused at start (exit 1, the reason on stderr); a matching file is accepted.
#   cmake -DRT=<pathformer_rt> -DWORK=<scratch dir> -P rt_extrinsics_smoke.cmake
cmake_minimum_required(VERSION 3.22)
foreach(v RT WORK)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "rt_extrinsics_smoke.cmake: -D${v}=... is required")
  endif()
endforeach()
file(MAKE_DIRECTORY ${WORK})
set(pose "T_base_camera:\n  translation_m: [0.62, 0.0, 0.95]\n  rotation_xyzw: [0.679, 0.679, -0.197, -0.197]\n")
file(WRITE ${WORK}/good.yaml "camera_serial: \"844212070123\"\ncalibration:\n  setup: eye_to_hand\n  views: 15\n${pose}")
file(WRITE ${WORK}/noserial.yaml "${pose}")
file(WRITE ${WORK}/malformed.yaml "camera_serial: \"844212070123\"\nT_base_camera:\n  translation_m: [0.62, 0.0]\n  rotation_xyzw: [0, 0, 0, 1]\n")
file(WRITE ${WORK}/inhand.yaml "camera_serial: \"844212070123\"\nT_flange_camera:\n  translation_m: [0, 0, 0.03]\n  rotation_xyzw: [0, 0, 0, 1]\n")

# name|extrinsics file|configured serial|message expected on stderr
set(cases
  "missing|${WORK}/nope.yaml|844212070123|cannot open extrinsics file"
  "malformed|${WORK}/malformed.yaml|844212070123|T_base_camera.translation_m must be a list of 3 numbers"
  "other_camera|${WORK}/good.yaml|000000000001|is for camera '844212070123', not for the configured camera '000000000001'"
  "no_serial_configured|${WORK}/good.yaml||no camera_serial is configured"
  "no_serial_in_file|${WORK}/noserial.yaml|844212070123|has no camera_serial"
  "eye_in_hand|${WORK}/inhand.yaml|844212070123|eye-in-hand calibration")
foreach(case IN LISTS cases)
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 file)
  list(GET parts 2 serial)
  list(GET parts 3 want)
  set(args --lcm-url memq:// --extrinsics ${file})
  if(serial)
    list(APPEND args --camera-serial ${serial})
  endif()
  execute_process(COMMAND ${RT} ${args} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 60)
  if(NOT rc EQUAL 1)
    message(FATAL_ERROR "pathformer_rt ${name}: exit '${rc}', expected 1 (stderr '${err}')")
  endif()
  string(FIND "${err}" "${want}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "pathformer_rt ${name}: stderr lacks '${want}': '${err}'")
  endif()
endforeach()

# The matching file passes the check: the daemon goes on to build its models (stopped after 5 s).
execute_process(COMMAND ${RT} --lcm-url memq:// --extrinsics ${WORK}/good.yaml --camera-serial 844212070123
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 5)
foreach(bad "init_failed" "extrinsics")
  string(FIND "${err}" "${bad}" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "pathformer_rt with a matching extrinsics file: stderr has '${bad}': '${err}'")
  endif()
endforeach()
# --dump-config shows the configured camera.
execute_process(COMMAND ${RT} --camera-serial 844212070123 --dump-config RESULT_VARIABLE rc OUTPUT_VARIABLE out)
string(FIND "${out}" "camera_serial: 844212070123" at)
if(NOT rc EQUAL 0 OR at EQUAL -1)
  message(FATAL_ERROR "pathformer_rt --dump-config lacks camera_serial: '${out}'")
endif()
message(STATUS "rt_extrinsics_smoke: ok")
