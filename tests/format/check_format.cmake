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
set(unformatted "")
foreach(f ${files})
  execute_process(COMMAND ${CLANG_FORMAT} --style=file --dry-run --Werror "${f}"
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT rc EQUAL 0)
    file(RELATIVE_PATH rel "${ROOT}" "${f}")
    string(APPEND unformatted "\n  ${rel}")
  endif()
endforeach()
if(unformatted)
  message(FATAL_ERROR "not formatted by .clang-format (clang-format -i fixes them):${unformatted}")
endif()
message(STATUS "check_format: ${count} files formatted")
