# Run after lcm-gen (proto_lcm/CMakeLists.txt): tightens the generated C++ string decoders.
# lcm-gen 1.3's decoder checks a string's length field only against the bytes left
# (`if (len > maxlen - pos) return -1;`), so a negative length passes and `len - 1` is handed to
# std::string::assign; for INT32_MIN that is signed overflow (in practice INT32_MAX bytes read past
# the buffer: one crafted UDP packet crashes the receiver). Found by fuzzing (tests/fuzz). A length
# must include the terminating NUL, so it is at least 1.
#   cmake -DDIR=<generated cpp dir>/pathformer_lcm -P harden_generated.cmake
file(GLOB _headers "${DIR}/*.hpp")
set(_patched 0)
foreach(h ${_headers})
  file(READ "${h}" _text)
  string(REGEX REPLACE "if\\(([A-Za-z0-9_]+) > maxlen - pos\\) return -1;"
         "if(\\1 < 1 || \\1 > maxlen - pos) return -1;" _new "${_text}")
  if(NOT _new STREQUAL _text)
    file(WRITE "${h}" "${_new}")
    math(EXPR _patched "${_patched} + 1")
  endif()
endforeach()
message(STATUS "harden_generated: string length checks tightened in ${_patched} headers")
