# Smoke test of pathformer_rt's configuration edge (ctest -R rt_config_smoke): the shipped
# config/pathformer_rt.yaml loads and --dump-config shows its planning values; bad files are
# refused with a clear message and exit 2, before anything starts.
#   cmake -DRT=<pathformer_rt> -DWORK=<scratch dir> -P rt_config_smoke.cmake
cmake_minimum_required(VERSION 3.22)
foreach(v RT WORK)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "rt_config_smoke.cmake: -D${v}=... is required")
  endif()
endforeach()
file(MAKE_DIRECTORY ${WORK})

execute_process(COMMAND ${RT} --dump-config RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 60)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "pathformer_rt --dump-config failed (${rc}): ${err}")
endif()
foreach(want "max_beam_width: 8" "retry_beam_width: 5" "detour_retry_ratio: 0" "smooth_path: true" "dry_run: false")
  string(FIND "${out}" "${want}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "pathformer_rt --dump-config lacks '${want}':\n${out}")
  endif()
endforeach()
# No daemon-wide decoder: each request names its own, and the dump shows only what is read.
string(FIND "${out}" "decoder:" at)
if(NOT at EQUAL -1)
  message(FATAL_ERROR "pathformer_rt --dump-config shows a decoder key it does not use:\n${out}")
endif()

# name|file content|message expected on stderr
set(bad_cases
  "retry_above_max|planning:\n  retry_beam_width: 9\n|retry_beam_width outside [0, max_beam_width]"
  "retry_negative|planning:\n  retry_beam_width: -1\n|retry_beam_width outside"
  "retry_not_int|planning:\n  retry_beam_width: five\n|retry_beam_width"
  "typo|planning:\n  retry_beam_widht: 5\n|retry_beam_widht"
  "decoder|planning:\n  decoder: beam\n|unknown key 'decoder'"
  "detour_below_one|planning:\n  detour_retry_ratio: 0.5\n|detour_retry_ratio must be 0 (off) or in [1, 10]"
  "detour_nan|planning:\n  detour_retry_ratio: .nan\n|detour_retry_ratio"
  "dry_run_not_bool|safety:\n  dry_run: maybe\n|dry_run"
  "smooth_not_bool|planning:\n  smooth_path: maybe\n|smooth_path"
  # Found by fuzzing: a group that is not a mapping threw out of the loader (abort at start).
  "group_scalar|planning: 5\n|group_scalar.yaml"
  "group_sequence|requests:\n  - 1\n  - 2\n|group_sequence.yaml"
  "key_not_scalar|? [a, b]\n: 1\n|key_not_scalar.yaml")
foreach(case IN LISTS bad_cases)
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 text)
  list(GET parts 2 want)
  string(REPLACE "\\n" "\n" text "${text}")
  set(f ${WORK}/${name}.yaml)
  file(WRITE ${f} "${text}")
  execute_process(COMMAND ${RT} --config ${f} --dump-config
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 60)
  if(NOT rc EQUAL 2)
    message(FATAL_ERROR "pathformer_rt --config ${name}.yaml: exit ${rc}, expected 2 (stdout '${out}')")
  endif()
  string(FIND "${err}" "${want}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "pathformer_rt --config ${name}.yaml: stderr lacks '${want}': '${err}'")
  endif()
endforeach()
# The channels file: each channel's LCM type must be the one the codecs carry on it.
set(bad_channel_cases
  "type_other|channels:\n  plan: {name: PATHFORMER_PLAN, type: status_t}\n|channels.plan.type: 'status_t'"
  "type_unknown|channels:\n  status: {name: S, type: nothing_t}\n|channels.status.type"
  "type_typo|channels:\n  status: {name: S, typ: status_t}\n|unknown key 'typ'"
  "name_empty|channels:\n  status: {name: '', type: status_t}\n|empty channel name"
  "channels_scalar|channels: 5\n|channels: not a mapping")
foreach(case IN LISTS bad_channel_cases)
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 text)
  list(GET parts 2 want)
  string(REPLACE "\\n" "\n" text "${text}")
  set(f ${WORK}/channels_${name}.yaml)
  file(WRITE ${f} "${text}")
  execute_process(COMMAND ${RT} --channels ${f} --dump-config
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 60)
  if(NOT rc EQUAL 2)
    message(FATAL_ERROR "pathformer_rt --channels channels_${name}.yaml: exit ${rc}, expected 2 (stdout '${out}')")
  endif()
  string(FIND "${err}" "${want}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "pathformer_rt --channels channels_${name}.yaml: stderr lacks '${want}': '${err}'")
  endif()
endforeach()
message(STATUS "rt_config_smoke: ok")
