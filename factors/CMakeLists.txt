# vif_factors: thin Ceres wrappers of the core models, the state manifold and
# the sliding-window / batch smoother built from them.
vif_library(factors)
target_link_libraries(vif_factors PUBLIC vif_core Ceres::ceres)
target_compile_definitions(vif_factors PRIVATE VIF_VERSION="${VIF_VERSION_STRING}")
