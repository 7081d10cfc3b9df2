# vif_testing (vif::testing, installed): the testing kit for gtest suites against vif —
# factor Jacobian checks through ⊞ with ceres::GradientChecker, numerical derivatives
# through ⊞/⊟, random states, simulated-flight fixtures with the true state, and NEES
# with its χ² bands over seeded Monte-Carlo runs.
vif_library(testing)
target_link_libraries(vif_testing PUBLIC vif_factors vif_estimation vif_sim Ceres::ceres GTest::gtest)
# Where FlightFixture finds the rig configs: the source tree here; the installed package
# sets its own (vifConfig.cmake).
target_compile_definitions(vif_testing PUBLIC
  $<BUILD_INTERFACE:VIF_SHIPPED_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config">)
