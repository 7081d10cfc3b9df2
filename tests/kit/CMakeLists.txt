# vif_testing (vif::testing, installed): the testing kit for gtest suites against vif —
# factor Jacobian checks through ⊞ with ceres::GradientChecker, numerical derivatives
# through ⊞/⊟, random states, simulated-flight fixtures with the true state, and NEES
# with its χ² bands over seeded Monte-Carlo runs.
file(GLOB VIF_TESTING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(vif_testing ${VIF_TESTING_SOURCES})
add_library(vif::testing ALIAS vif_testing)
set_target_properties(vif_testing PROPERTIES EXPORT_NAME testing)
target_include_directories(vif_testing PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(vif_testing PUBLIC vif_factors Ceres::ceres GTest::gtest)
# Where FlightFixture finds the rig configs: the source tree here; the installed package
# sets its own (vifConfig.cmake).
target_compile_definitions(vif_testing PUBLIC
  $<BUILD_INTERFACE:VIF_SHIPPED_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config">)
vif_warnings(vif_testing)
install(TARGETS vif_testing EXPORT vifTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
