# Every C++ file of the tree is formatted by .clang-format. Run with -DROOT=<tree>
# -DCLANG_FORMAT=<program>; the files that differ are named and fail the check
# (clang-format -i fixes them). The layering and docs fixtures are exempt.
cmake_minimum_required(VERSION 3.16)
foreach(var ROOT CLANG_FORMAT)
  if(NOT ${var})
    message(FATAL_ERROR "check_format.cmake: -D${var}=... is required")
  endif()
endforeach()
file(GLOB_RECURSE files "${ROOT}/core/*.cc" "${ROOT}/core/*.h" "${ROOT}/factors/*.cc" "${ROOT}/factors/*.h"
     "${ROOT}/frontend/*.cc" "${ROOT}/frontend/*.h" "${ROOT}/tools/*.cc" "${ROOT}/tools/*.h"
     "${ROOT}/tests/*.cc" "${ROOT}/tests/*.h")
list(FILTER files EXCLUDE REGEX "/tests/(layering|docs)/violation/")
list(LENGTH files count)
if(count EQUAL 0)
  message(FATAL_ERROR "check_format.cmake: no C++ file under ${ROOT}")
endif()
# One clang-format for all of them (a process per file took 13 s); it names each place that
# differs as "<file>:<line>:<col>: error: code should be clang-formatted".
execute_process(COMMAND ${CLANG_FORMAT} --style=file --dry-run --Werror ${files}
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE report)
if(NOT rc EQUAL 0)
  string(REGEX MATCHALL "[^\n]*:[0-9]+:[0-9]+: error: code should be clang-formatted" places "${report}")
  set(unformatted "")
  foreach(place ${places})
    string(REGEX REPLACE ":[0-9]+:[0-9]+: error: code should be clang-formatted$" "" f "${place}")
    file(RELATIVE_PATH rel "${ROOT}" "${f}")
    list(APPEND unformatted "${rel}")
  endforeach()
  list(REMOVE_DUPLICATES unformatted)
  if(NOT unformatted)
    message(FATAL_ERROR "clang-format failed (${rc}):\n${report}")
  endif()
  list(JOIN unformatted "\n  " unformatted)
  message(FATAL_ERROR "not formatted by .clang-format (clang-format -i fixes them):\n  ${unformatted}")
endif()
message(STATUS "check_format: ${count} files formatted")
