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
