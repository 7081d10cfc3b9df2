# vif_core: state, conventions, the models (written once), config, I/O,
# simulator, evaluation and the EKF. Depends on Eigen, nlohmann-json (public: the JSON
# results of its functions are nlohmann-json values), Ceres' types (the smoother's linear
# solver is a config key) and, privately, yaml-cpp (no public header uses it).
file(GLOB_RECURSE VIF_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(vif_core ${VIF_CORE_SOURCES})
add_library(vif::core ALIAS vif_core)
set_target_properties(vif_core PROPERTIES EXPORT_NAME core)
target_include_directories(vif_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(vif_core PUBLIC Eigen3::Eigen Ceres::ceres nlohmann_json::nlohmann_json PRIVATE yaml-cpp)
target_compile_definitions(vif_core PRIVATE VIF_VERSION="${VIF_VERSION_STRING}")
vif_warnings(vif_core)
install(TARGETS vif_core EXPORT vifTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
