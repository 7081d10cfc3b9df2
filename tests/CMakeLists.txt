# Every test links gtest_main; real-data tests carry the label "realdata".
function(vif_test name)
  cmake_parse_arguments(T "" "" "LIBS;LABELS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main vif_test_support)
  vif_warnings(${name})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "VIF_DATA_DIR_DEFAULT=${PROJECT_SOURCE_DIR}/../shared/data;VIF_SOURCE_DIR=${PROJECT_SOURCE_DIR};VIF_BINARY=$<TARGET_FILE:vif>")
  if(T_LABELS)
    set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}")
  endif()
endfunction()

add_library(vif_test_support STATIC support/test_support.cc)
target_include_directories(vif_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vif_test_support PUBLIC vif_core GTest::gtest)

# --- core models ---
vif_test(test_so3 LIBS vif_core)
vif_test(test_state LIBS vif_core)
vif_test(test_camera LIBS vif_core)
vif_test(test_process_model LIBS vif_core)
vif_test(test_measurement_models LIBS vif_core)

# --- trajectory I/O, JSON and evaluation: the RealData* suites run as separate ctest entries ---
foreach(t test_trajectory_io test_evaluate)
  vif_test(${t} LIBS vif_core)
  set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT "GTEST_FILTER=-RealData*")
  add_test(NAME ${t}_realdata COMMAND ${t})
  set_tests_properties(${t}_realdata PROPERTIES LABELS realdata
    ENVIRONMENT "GTEST_FILTER=RealData*;VIF_DATA_DIR_DEFAULT=${PROJECT_SOURCE_DIR}/../shared/data;VIF_SOURCE_DIR=${PROJECT_SOURCE_DIR};VIF_BINARY=$<TARGET_FILE:vif>")
endforeach()
# --- simulator: one binary, its real-data tests run as a separate ctest entry ---
vif_test(test_simulator LIBS vif_core)
set_property(TEST test_simulator APPEND PROPERTY ENVIRONMENT "GTEST_FILTER=-RealData*")
add_test(NAME test_simulator_realdata COMMAND test_simulator)
set_tests_properties(test_simulator_realdata PROPERTIES LABELS realdata
  ENVIRONMENT "GTEST_FILTER=RealData*;VIF_DATA_DIR_DEFAULT=${PROJECT_SOURCE_DIR}/../shared/data;VIF_SOURCE_DIR=${PROJECT_SOURCE_DIR};VIF_BINARY=$<TARGET_FILE:vif>")

# --- config and log I/O: the RealData* suites run as separate ctest entries ---
foreach(t test_config test_euroc_io)
  vif_test(${t} LIBS vif_core)
  set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT "GTEST_FILTER=-RealData*")
  add_test(NAME ${t}_realdata COMMAND ${t})
  set_tests_properties(${t}_realdata PROPERTIES LABELS realdata
    ENVIRONMENT "GTEST_FILTER=RealData*;VIF_DATA_DIR_DEFAULT=${PROJECT_SOURCE_DIR}/../shared/data;VIF_SOURCE_DIR=${PROJECT_SOURCE_DIR};VIF_BINARY=$<TARGET_FILE:vif>")
endforeach()
