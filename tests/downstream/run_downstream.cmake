# The ctest entry test_downstream_consumer, run with `cmake -P`:
#   1. cmake --install VIF_BUILD_DIR --prefix WORK_DIR/prefix; check its layout and that
#      the installed `vif --version` runs
#   2. configure tests/downstream with CMAKE_PREFIX_PATH=WORK_DIR/prefix into WORK_DIR/build
#   3. build it (-j2)
#   4. run its gtest binaries (one on the libraries, one on the testing kit, one on a
#      single layer's library)
# Any failing step fails the script (FATAL_ERROR, non-zero exit). WORK_DIR is wiped
# first, and removed again after a success (kept after a failure, to look into).
# Required -D variables: VIF_BUILD_DIR, DOWNSTREAM_SOURCE_DIR, WORK_DIR.
# Optional: CMAKE_BUILD_TYPE, CMAKE_CXX_COMPILER, CMAKE_GENERATOR.
cmake_minimum_required(VERSION 3.16)

foreach(var VIF_BUILD_DIR DOWNSTREAM_SOURCE_DIR WORK_DIR)
  if(NOT ${var})
    message(FATAL_ERROR "run_downstream.cmake: -D${var}=... is required")
  endif()
endforeach()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(prefix "${WORK_DIR}/prefix")
set(build "${WORK_DIR}/build")
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

# Runs one step; stops with its output when it fails.
function(run_step name)
  message(STATUS "downstream: ${name}")
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "downstream: step '${name}' failed (${rc}):\n${out}")
  endif()
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

run_step(install ${CMAKE_COMMAND} --install "${VIF_BUILD_DIR}" --prefix "${prefix}")
foreach(installed include/vif/core/state.h include/vif/factors/state_manifold.h
                  include/vif/frontend include/vif/testing/factor_testing.h bin/vif share/vif/config/ardrone_sim.yaml
                  lib/cmake/vif/vifConfig.cmake lib/cmake/vif/vifConfigVersion.cmake)
  if(NOT EXISTS "${prefix}/${installed}")
    message(FATAL_ERROR "downstream: the install lacks ${installed}")
  endif()
endforeach()

run_step("installed vif --version" "${prefix}/bin/vif" --version)
if(NOT step_output MATCHES "[0-9]+\\.[0-9]+\\.[0-9]+")
  message(FATAL_ERROR "downstream: 'vif --version' printed no version: ${step_output}")
endif()

set(configure_args -S "${DOWNSTREAM_SOURCE_DIR}" -B "${build}"
    "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}")
if(CMAKE_GENERATOR)
  list(APPEND configure_args -G "${CMAKE_GENERATOR}")
endif()
if(CMAKE_CXX_COMPILER)
  list(APPEND configure_args "-DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}")
endif()
run_step(configure ${CMAKE_COMMAND} ${configure_args})
run_step(build ${CMAKE_COMMAND} --build "${build}" -j2)
run_step(test "${build}/vif_downstream_test")
message(STATUS "downstream: ${step_output}")
run_step("test with the kit" "${build}/vif_downstream_kit_test")
message(STATUS "downstream: ${step_output}")
run_step("test of one layer (vif::eval)" "${build}/vif_downstream_eval_test")
message(STATUS "downstream: ${step_output}")
file(REMOVE_RECURSE "${WORK_DIR}")
