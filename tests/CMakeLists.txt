# Test tiers, as ctest labels (README, Tests):
#   unit         every suite not in another tier; `bash tools/test.sh` runs these
#   slow         suites that fly whole estimator runs (minutes under the sanitizers)
#   statistical  seeded Monte-Carlo suites whose name says so (*MonteCarlo*, *OverSeededRuns*)
#   realdata     suites on the real EuRoC data (RealData*); they look for it in $VIF_DATA_DIR
#   install      installs this build and builds tests/downstream against it
#   bench, fuzz  benchmark smoke runs and the fuzz harnesses' kept inputs
# A test binary's statistical and RealData* suites run as their own ctest entries,
# `<name>_statistical` and `<name>_realdata`, selected by a gtest filter; those of a slow
# binary are labelled slow too.
set(VIF_STATISTICAL_SUITES "*MonteCarlo*:*OverSeededRuns*")

# vif_test(name LIBS ... [LABELS slow]): builds tests/<name>.cc with gtest_main and
# registers its tiers. LABELS replaces the default tier `unit` of `<name>`.
function(vif_test name)
  cmake_parse_arguments(T "" "" "LIBS;LABELS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main vif_test_support)
  vif_warnings(${name})
  set(environment "VIF_DATA_DIR_DEFAULT=${PROJECT_SOURCE_DIR}/../shared/data;VIF_SOURCE_DIR=${PROJECT_SOURCE_DIR};VIF_BINARY=$<TARGET_FILE:vif>")
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cc source)
  set(excluded "")
  foreach(tier realdata statistical)
    if(tier IN_LIST T_LABELS)
      continue()
    endif()
    if(tier STREQUAL "realdata")
      set(pattern "RealData*")
      string(REGEX MATCH "TEST(_F)?\\(RealData" found "${source}")
    else()
      set(pattern "${VIF_STATISTICAL_SUITES}")
      string(REGEX MATCH "TEST(_F)?\\([A-Za-z]+, [A-Za-z]*(MonteCarlo|OverSeededRuns)" found "${source}")
    endif()
    if(found)
      add_test(NAME ${name}_${tier} COMMAND ${name})
      set(labels ${tier})
      if("slow" IN_LIST T_LABELS)
        list(APPEND labels slow)
      endif()
      set_tests_properties(${name}_${tier} PROPERTIES LABELS "${labels}"
        ENVIRONMENT "GTEST_FILTER=${pattern};${environment}")
      list(APPEND excluded "${pattern}")
    endif()
  endforeach()
  add_test(NAME ${name} COMMAND ${name})
  if(excluded)
    list(JOIN excluded ":" excluded)
    list(APPEND environment "GTEST_FILTER=-${excluded}")
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}" ENVIRONMENT "${environment}")
endfunction()

add_subdirectory(kit)

add_library(vif_test_support STATIC support/test_support.cc)
target_include_directories(vif_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vif_test_support PUBLIC vif_core vif_testing GTest::gtest)

# --- core models ---
vif_test(test_so3 LIBS vif_core)
vif_test(test_state LIBS vif_core)
vif_test(test_camera LIBS vif_core)
vif_test(test_process_model LIBS vif_core)
vif_test(test_vehicle_cross_terms LIBS vif_core)
vif_test(test_measurement_models LIBS vif_core)

# --- trajectory I/O, evaluation, simulator, config and log I/O: RealData* suites split off ---
vif_test(test_trajectory_io LIBS vif_core)
vif_test(test_evaluate LIBS vif_core)
vif_test(test_simulator LIBS vif_core)
vif_test(test_config LIBS vif_core yaml-cpp)
vif_test(test_euroc_io LIBS vif_core)
vif_test(test_standstill LIBS vif_core)
vif_test(test_ekf LIBS vif_core)
vif_test(test_runner LIBS vif_core)
# --- smoother factors (Ceres) ---
vif_test(test_factors LIBS vif_smoother)
vif_test(test_estimators_realdata LIBS vif_smoother LABELS realdata)

# --- layering: no source includes a header of a higher layer (tests/layering); the
# fixture tree `violation` holds one such include, which the check must name ---
add_test(NAME test_layering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
                                    -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layers.cmake)
add_test(NAME test_layering_names_a_violation
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/layering/violation
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layers.cmake)
set_tests_properties(test_layering test_layering_names_a_violation PROPERTIES LABELS unit)
set_tests_properties(test_layering_names_a_violation PROPERTIES
  PASS_REGULAR_EXPRESSION "core/src/bad_include.cc:2: includes a higher layer: vif/smoother/smoother.h \\(smoother\\) from base")

# --- documentation: every model and factor header carries its formulas (tests/docs);
# the fixture tree `violation` holds one without, which the check must name. With
# Doxygen, test_docs renders the docs with warnings as errors ---
add_test(NAME test_docs_math COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
                                     -P ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_math.cmake)
add_test(NAME test_docs_math_names_a_header_without
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/docs/violation
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_math.cmake)
set_tests_properties(test_docs_math_names_a_header_without PROPERTIES
  PASS_REGULAR_EXPRESSION "factors/include/vif/factors/bare_factor.h: no formula")
set_tests_properties(test_docs_math test_docs_math_names_a_header_without PROPERTIES LABELS unit)
if(DOXYGEN_FOUND)
  add_test(NAME test_docs COMMAND Doxygen::doxygen ${CMAKE_BINARY_DIR}/Doxyfile
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(test_docs PROPERTIES LABELS unit)
endif()

# --- formatting: every C++ file as .clang-format says (tests/format) ---
find_program(VIF_CLANG_FORMAT NAMES clang-format clang-format-14)
if(VIF_CLANG_FORMAT)
  add_test(NAME test_format COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -DCLANG_FORMAT=${VIF_CLANG_FORMAT}
                                    -P ${CMAKE_CURRENT_SOURCE_DIR}/format/check_format.cmake)
  set_tests_properties(test_format PROPERTIES LABELS unit)
endif()

# --- layering at link time: each library's every object, linked with only the libraries
# it declares; a call into a higher (undeclared) layer is an undefined symbol, and the
# build fails ---
foreach(lib base sim eval calib estimation ekf factors smoother frontend app)
  add_executable(layer_link_${lib} layering/link_main.cc)
  target_link_libraries(layer_link_${lib} PRIVATE -Wl,--whole-archive vif_${lib} -Wl,--no-whole-archive)
endforeach()

# --- install + consume: installs this build into a temporary prefix, then configures,
# builds (-j2) and runs tests/downstream, a stand-alone project using find_package(vif) ---
add_test(NAME test_downstream_consumer
  COMMAND ${CMAKE_COMMAND} -DVIF_BUILD_DIR=${PROJECT_BINARY_DIR}
          -DDOWNSTREAM_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/downstream
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/downstream_work
          -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE} -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
          "-DCMAKE_GENERATOR=${CMAKE_GENERATOR}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/downstream/run_downstream.cmake)
set_tests_properties(test_downstream_consumer PROPERTIES LABELS install PROCESSORS 2 TIMEOUT 900)

# --- EKF image-cycle benchmark (Google Benchmark); ctest only smoke-runs it ---
add_executable(bench_ekf bench_ekf.cc)
target_link_libraries(bench_ekf PRIVATE vif_app benchmark::benchmark)
target_compile_definitions(bench_ekf PRIVATE VIF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
vif_warnings(bench_ekf)
add_test(NAME bench_ekf_smoke COMMAND bench_ekf --benchmark_min_time=0.01 --benchmark_repetitions=1)
set_tests_properties(bench_ekf_smoke PROPERTIES LABELS bench)
vif_test(test_cli_run LIBS vif_core)
# --- tools: drag calibration, comparison library, progress bar, CLI ---
vif_test(test_tools_calibrate_drag LIBS vif_core)
vif_test(test_tools_compare LIBS vif_app LABELS slow)
vif_test(test_smoother LIBS vif_smoother LABELS slow)
vif_test(test_degraded LIBS vif_app LABELS slow)
vif_test(test_tools_progress LIBS vif_core)
target_sources(test_tools_progress PRIVATE ${PROJECT_SOURCE_DIR}/tools/progress.cc ${PROJECT_SOURCE_DIR}/tools/cli.cc)
target_include_directories(test_tools_progress PRIVATE ${PROJECT_SOURCE_DIR}/tools)
vif_test(test_tools_cli LIBS vif_core)
vif_test(test_tools_dispatch LIBS vif_core)
target_sources(test_tools_dispatch PRIVATE ${PROJECT_SOURCE_DIR}/tools/cli.cc)
target_include_directories(test_tools_dispatch PRIVATE ${PROJECT_SOURCE_DIR}/tools)
vif_test(test_output_folder LIBS vif_core)

# --- image front end: tracker, renderer, real-frame tracking (RealData* split off) ---
vif_test(test_frontend LIBS vif_frontend)
vif_test(test_frontend_flight LIBS vif_frontend vif_smoother LABELS slow)
vif_test(test_frontend_cli LIBS vif_core)
add_executable(bench_frontend bench_frontend.cc)
target_link_libraries(bench_frontend PRIVATE vif_frontend vif_ekf benchmark::benchmark)
target_compile_definitions(bench_frontend PRIVATE VIF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
vif_warnings(bench_frontend)
add_test(NAME bench_frontend_smoke COMMAND bench_frontend --benchmark_min_time=0.01 --benchmark_repetitions=1)
set_tests_properties(bench_frontend_smoke PROPERTIES LABELS bench)

# --- fuzz harnesses replayed over their seed corpus and kept crash inputs (tests/fuzz) ---
if(NOT VIF_FUZZ)
  add_subdirectory(fuzz)
endif()
