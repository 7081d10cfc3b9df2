# A stand-alone consumer of an installed vif: what another project's gtest suite
# does. Configure with CMAKE_PREFIX_PATH=<vif install prefix>; run_downstream.cmake
# (the ctest entry test_downstream_consumer) installs, configures, builds and runs it.
cmake_minimum_required(VERSION 3.16)
project(vif_downstream LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(vif 0.1 REQUIRED)
find_package(GTest REQUIRED)

add_executable(vif_downstream_test downstream_test.cc)
target_link_libraries(vif_downstream_test PRIVATE vif::core vif::factors GTest::gtest_main)
target_compile_options(vif_downstream_test PRIVATE -Wall -Wextra -Wpedantic)
# vifConfig.cmake says where the installed rig configs are.
target_compile_definitions(vif_downstream_test PRIVATE VIF_INSTALLED_CONFIG_DIR="${vif_CONFIG_DIR}")

# One layer alone: evaluation, without the estimators.
add_executable(vif_downstream_eval_test eval_test.cc)
target_link_libraries(vif_downstream_eval_test PRIVATE vif::eval GTest::gtest_main)
target_compile_options(vif_downstream_eval_test PRIVATE -Wall -Wextra -Wpedantic)

# A suite on the installed testing kit.
add_executable(vif_downstream_kit_test kit_test.cc)
target_link_libraries(vif_downstream_kit_test PRIVATE vif::testing vif::ekf GTest::gtest_main)
target_compile_options(vif_downstream_kit_test PRIVATE -Wall -Wextra -Wpedantic)

enable_testing()
add_test(NAME vif_downstream_test COMMAND vif_downstream_test)
add_test(NAME vif_downstream_kit_test COMMAND vif_downstream_kit_test)
add_test(NAME vif_downstream_eval_test COMMAND vif_downstream_eval_test)
