# vif_frontend: image front end (FAST, patch matching, descriptor matcher) on OpenCV;
# the renderer reads its scene with yaml-cpp (privately).
vif_library(frontend)
target_link_libraries(vif_frontend PUBLIC vif_estimation vif_sim ${OpenCV_LIBS} PRIVATE yaml-cpp)
target_include_directories(vif_frontend SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
