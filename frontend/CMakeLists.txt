# vif_frontend: image front end (FAST, patch matching, descriptor matcher) on OpenCV;
# the renderer reads its scene with yaml-cpp (privately).
file(GLOB_RECURSE VIF_FRONTEND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(vif_frontend ${VIF_FRONTEND_SOURCES})
add_library(vif::frontend ALIAS vif_frontend)
set_target_properties(vif_frontend PROPERTIES EXPORT_NAME frontend)
target_include_directories(vif_frontend PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(vif_frontend PUBLIC vif_core ${OpenCV_LIBS} PRIVATE yaml-cpp)
target_include_directories(vif_frontend SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
vif_warnings(vif_frontend)
install(TARGETS vif_frontend EXPORT vifTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
