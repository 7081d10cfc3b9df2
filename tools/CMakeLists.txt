# The vif executable: thin subcommands over the libraries.
file(GLOB VIF_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(vif ${VIF_TOOL_SOURCES})
target_link_libraries(vif PRIVATE vif_core vif_app vif_frontend)
target_compile_definitions(vif PRIVATE VIF_VERSION="${VIF_VERSION_STRING}"
                                       VIF_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
vif_warnings(vif)
install(TARGETS vif EXPORT vifTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
