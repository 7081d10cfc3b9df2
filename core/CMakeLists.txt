# vif_core: state, conventions, the models (written once), config, I/O,
# simulator, evaluation and the EKF. Depends on Eigen, nlohmann-json (public: the JSON
# results of its functions are nlohmann-json values), Ceres' types (the smoother's linear
# solver is a config key) and, privately, yaml-cpp (no public header uses it).
vif_library(core)
target_link_libraries(vif_core PUBLIC Eigen3::Eigen Ceres::ceres nlohmann_json::nlohmann_json PRIVATE yaml-cpp)
target_compile_definitions(vif_core PRIVATE VIF_VERSION="${VIF_VERSION_STRING}")
