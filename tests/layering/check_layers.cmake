# The layering check, run with `cmake -DROOT=<tree> -P check_layers.cmake`: every
# `#include "vif/..."` in the tree's core/, factors/, frontend/ and tools/ sources must name
# a header of the including file's own layer or of a lower one. Layers, low to high (a
# source belongs to the first whose folder holds it; README, Architecture):
#   base        core/include/vif/{core,io}, core/src/*.cc, core/src/io   models, config, log I/O
#   sim         core/*/sim          the simulator
#   eval        core/*/eval         trajectory evaluation
#   calib       core/*/calib        drag calibration
#   estimation  core/*/pipeline     the estimator interface and the runner
#   ekf         core/*/ekf          the reference filter
#   factors     factors/include/vif/factors, factors/src/*.cc   Ceres factors, the manifold
#   smoother    factors/*/smoother  the sliding window and batch
#   frontend    frontend/           images: tracker, renderer
#   app         factors/*/pipeline  compare, reports and plots
#   tools       tools/              the vif command
# Any violation is listed (file, line, header, both layers) and fails the check.
cmake_minimum_required(VERSION 3.16)
if(NOT ROOT)
  message(FATAL_ERROR "check_layers.cmake: -DROOT=<source tree> is required")
endif()

set(layers base sim eval calib estimation ekf factors smoother frontend app tools)
set(base_dirs core/include/vif/core core/include/vif/io core/src/io)
set(sim_dirs core/include/vif/sim core/src/sim)
set(eval_dirs core/include/vif/eval core/src/eval)
set(calib_dirs core/include/vif/calib core/src/calib)
set(estimation_dirs core/include/vif/pipeline core/src/pipeline)
set(ekf_dirs core/include/vif/ekf core/src/ekf)
set(factors_dirs factors/include/vif/factors)
set(smoother_dirs factors/include/vif/smoother factors/src/smoother)
set(frontend_dirs frontend)
set(app_dirs factors/include/vif/pipeline factors/src/pipeline)
set(tools_dirs tools)
# Sources directly in a library's src/ (not in a concern folder).
set(base_top core/src)
set(factors_top factors/src)

# LAYER_OUT: the index of the layer holding `rel` (a path relative to ROOT), or -1.
function(layer_of rel LAYER_OUT)
  set(index 0)
  foreach(layer IN LISTS layers)
    foreach(dir IN LISTS ${layer}_dirs)
      string(FIND "${rel}" "${dir}/" at)
      if(at EQUAL 0)
        set(${LAYER_OUT} ${index} PARENT_SCOPE)
        return()
      endif()
    endforeach()
    if(DEFINED ${layer}_top)
      get_filename_component(parent "${rel}" DIRECTORY)
      if(parent STREQUAL "${${layer}_top}")
        set(${LAYER_OUT} ${index} PARENT_SCOPE)
        return()
      endif()
    endif()
    math(EXPR index "${index} + 1")
  endforeach()
  set(${LAYER_OUT} -1 PARENT_SCOPE)
endfunction()

file(GLOB_RECURSE sources RELATIVE "${ROOT}"
     "${ROOT}/core/*.h" "${ROOT}/core/*.cc" "${ROOT}/factors/*.h" "${ROOT}/factors/*.cc"
     "${ROOT}/frontend/*.h" "${ROOT}/frontend/*.cc" "${ROOT}/tools/*.h" "${ROOT}/tools/*.cc")
set(violations "")
set(checked 0)
foreach(rel IN LISTS sources)
  layer_of("${rel}" from)
  if(from EQUAL -1)
    string(APPEND violations "\n  ${rel}: in no layer (add its folder to check_layers.cmake)")
    continue()
  endif()
  file(STRINGS "${ROOT}/${rel}" lines)
  set(line_no 0)
  foreach(line IN LISTS lines)
    math(EXPR line_no "${line_no} + 1")
    if(NOT line MATCHES "^[ \t]*#[ \t]*include[ \t]+\"(vif/[^\"]+)\"")
      continue()
    endif()
    set(header "${CMAKE_MATCH_1}")
    set(found "")
    foreach(root core/include factors/include frontend/include)
      if(EXISTS "${ROOT}/${root}/${header}")
        set(found "${root}/${header}")
        break()
      endif()
    endforeach()
    if(NOT found)
      continue()  # generated headers (the version) and the like
    endif()
    layer_of("${found}" to)
    math(EXPR checked "${checked} + 1")
    if(to GREATER from)
      list(GET layers ${from} from_name)
      list(GET layers ${to} to_name)
      string(APPEND violations
             "\n  ${rel}:${line_no}: includes a higher layer: ${header} (${to_name}) from ${from_name}")
    endif()
  endforeach()
endforeach()
if(violations)
  message(FATAL_ERROR "layering: ${violations}")
endif()
list(LENGTH sources files)
message(STATUS "layering: ${files} files, ${checked} vif includes, none from a lower layer to a higher one")
