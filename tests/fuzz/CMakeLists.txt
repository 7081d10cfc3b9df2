# One libFuzzer harness per input reader. With VIF_FUZZ (clang) each links libFuzzer's
# main and becomes `fuzz_<reader>`, which .ci/run runs on corpus/<reader>/. In the normal
# build the same harnesses link replay_main.cc instead: the ctest fuzz_regressions_<reader>
# runs each over its seed corpus and over regressions/<reader>/ (the crash inputs kept for
# good), so every build checks them, with or without clang.
set(VIF_FUZZ_HARNESSES imu_csv feature_csv groundtruth_csv trajectory sensor_yaml config replay)

if(NOT VIF_FUZZ)
  add_library(vif_fuzz_replay_main OBJECT replay_main.cc)
  vif_warnings(vif_fuzz_replay_main)
endif()
foreach(harness ${VIF_FUZZ_HARNESSES})
  set(target fuzz_${harness})
  add_executable(${target} ${target}.cc)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE vif_core)
  vif_warnings(${target})
  if(VIF_FUZZ)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    target_sources(${target} PRIVATE $<TARGET_OBJECTS:vif_fuzz_replay_main>)
    file(GLOB inputs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${harness}/*
                                       ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${harness}/*)
    add_test(NAME fuzz_regressions_${harness} COMMAND ${target} ${inputs})
    set_tests_properties(fuzz_regressions_${harness} PROPERTIES LABELS "unit;fuzz")
  endif()
endforeach()
# The config harness's $LOG holds the EuRoC sensor.yaml files of the sensor_yaml corpus.
target_compile_definitions(fuzz_config PRIVATE
                           VIF_FUZZ_SENSOR_YAML_DIR="${CMAKE_CURRENT_SOURCE_DIR}/corpus/sensor_yaml")
