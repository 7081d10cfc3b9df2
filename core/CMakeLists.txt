# core/ is six libraries, one per layer (the layer table in the README; tests/layering
# checks the includes, and the layer_link_* targets that no library calls a higher one):
#   vif_base        state, conventions, the models (written once), config, log I/O.
#                   Eigen, nlohmann-json (public: JSON results are nlohmann-json
#                   values), Ceres' types (the smoother's linear solver is a config key)
#                   and, privately, yaml-cpp.
#   vif_sim         the simulator and the semi-real generator
#   vif_eval        trajectory evaluation (ATE, RPE, NEES, alignment)
#   vif_calib       drag calibration
#   vif_estimation  the estimator interface, the runner, standstill detection
#   vif_ekf         the reference EKF
# vif_core gathers them for a consumer that wants all of core/.
vif_library(base SOURCE_DIRS . io)
target_link_libraries(vif_base PUBLIC Eigen3::Eigen Ceres::ceres nlohmann_json::nlohmann_json PRIVATE yaml-cpp)
vif_library(sim SOURCE_DIRS sim)
target_link_libraries(vif_sim PUBLIC vif_base)
vif_library(eval SOURCE_DIRS eval)
target_link_libraries(vif_eval PUBLIC vif_base)
vif_library(calib SOURCE_DIRS calib)
target_link_libraries(vif_calib PUBLIC vif_sim)
vif_library(estimation SOURCE_DIRS pipeline)
target_link_libraries(vif_estimation PUBLIC vif_eval vif_sim)
vif_library(ekf SOURCE_DIRS ekf)
target_link_libraries(vif_ekf PUBLIC vif_estimation)

add_library(vif_core INTERFACE)
add_library(vif::core ALIAS vif_core)
set_target_properties(vif_core PROPERTIES EXPORT_NAME core)
target_link_libraries(vif_core INTERFACE vif_base vif_sim vif_eval vif_calib vif_estimation vif_ekf)
install(TARGETS vif_core EXPORT vifTargets)
