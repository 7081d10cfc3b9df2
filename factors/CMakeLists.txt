# factors/ is three libraries, one per layer:
#   vif_factors   thin Ceres wrappers of the core models (one factor per file) and the
#                 state manifold
#   vif_smoother  the sliding window, its marginalisation and the full batch
#   vif_app       compare: the estimator factory, its Markdown report and plots
vif_library(factors SOURCE_DIRS .)
target_link_libraries(vif_factors PUBLIC vif_base Ceres::ceres)
vif_library(smoother SOURCE_DIRS smoother)
target_link_libraries(vif_smoother PUBLIC vif_factors vif_estimation)
vif_library(app SOURCE_DIRS pipeline)
target_link_libraries(vif_app PUBLIC vif_smoother vif_ekf vif_sim)
target_compile_definitions(vif_app PRIVATE VIF_VERSION="${VIF_VERSION_STRING}")
