# vif_factors: thin Ceres wrappers of the core models, the state manifold and
# the sliding-window / batch smoother built from them.
file(GLOB_RECURSE VIF_FACTORS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(vif_factors ${VIF_FACTORS_SOURCES})
add_library(vif::factors ALIAS vif_factors)
set_target_properties(vif_factors PROPERTIES EXPORT_NAME factors)
target_include_directories(vif_factors PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(vif_factors PUBLIC vif_core Ceres::ceres)
target_compile_definitions(vif_factors PRIVATE VIF_VERSION="${VIF_VERSION_STRING}")
vif_warnings(vif_factors)
install(TARGETS vif_factors EXPORT vifTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
