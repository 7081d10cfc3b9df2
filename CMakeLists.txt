cmake_minimum_required(VERSION 3.16)
project(vif VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VIF_BUILD_TESTS "Build the gtest suites and benchmarks" ON)
option(VIF_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VIF_FUZZ "Build the libFuzzer harnesses of tests/fuzz (needs clang)" OFF)

# Sanitizers apply to every target of the build (libraries, tools, tests), so a report
# in any of them stops the process: -fno-sanitize-recover makes UBSan fatal too. -O1
# (after the build type's -O3, so it wins) is the level the sanitizers are meant for and
# compiles the Eigen-heavy sources in a fraction of the time; -g1 gives file:line stacks.
# Eigen assumes an unaligned malloc under ASan and puts its own header before each heap
# block, while the Debian libraries (Ceres) are built without it and hand over blocks from
# glibc's 16-byte-aligned malloc: an Eigen matrix Ceres allocates and our code frees
# (ceres::GradientChecker::ProbeResults) would be freed through a header it does not
# have. EIGEN_MALLOC_ALREADY_ALIGNED=1 is what the release build uses on this platform.
if(VIF_SANITIZE OR VIF_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -O1 -g1)
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(VIF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "VIF_FUZZ needs clang (configure with -DCMAKE_CXX_COMPILER=clang++)")
  endif()
  # Coverage instrumentation for libFuzzer everywhere; only the harnesses link its main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

# Warnings on, for our own targets only.
function(vif_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
                                           -Wnon-virtual-dtor -Wno-deprecated-declarations)
endfunction()

# One of vif's installed libraries: vif_<name> (vif::<name>) from the sources under src/,
# headers under include/ (installed as they are), warnings on.
# vif_library(name [SOURCE_DIRS dir...]): the library vif_<name> (alias and export name
# vif::<name>) from src/**/*.cc of the current folder, or from the *.cc directly in each
# src/<dir> ("." for src itself) when SOURCE_DIRS are given. The folder's include/ is
# installed once.
function(vif_library name)
  cmake_parse_arguments(arg "" "" "SOURCE_DIRS" ${ARGN})
  if(arg_SOURCE_DIRS)
    set(sources "")
    foreach(dir ${arg_SOURCE_DIRS})
      file(GLOB dir_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${dir}/*.cc)
      list(APPEND sources ${dir_sources})
    endforeach()
  else()
    file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
  endif()
  add_library(vif_${name} ${sources})
  add_library(vif::${name} ALIAS vif_${name})
  set_target_properties(vif_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(vif_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  vif_warnings(vif_${name})
  install(TARGETS vif_${name} EXPORT vifTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  get_directory_property(headers_installed VIF_HEADERS_INSTALLED)
  if(NOT headers_installed)
    install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
    set_directory_properties(PROPERTIES VIF_HEADERS_INSTALLED ON)
  endif()
endfunction()

set(VIF_VERSION_STRING "${PROJECT_VERSION}")
add_subdirectory(core)
add_subdirectory(factors)
add_subdirectory(frontend)
add_subdirectory(tools)
if(VIF_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# The rendered documentation (docs/index.md and every public header, formulas by MathJax):
# `cmake --build build --target docs`, into build/docs/html. Without Doxygen there is no
# such target (and no test_docs).
find_package(Doxygen QUIET)
if(DOXYGEN_FOUND)
  set(VIF_DOCS_OUTPUT_DIR ${CMAKE_BINARY_DIR}/docs)
  configure_file(docs/Doxyfile.in ${CMAKE_BINARY_DIR}/Doxyfile @ONLY)
  add_custom_target(docs COMMAND Doxygen::doxygen ${CMAKE_BINARY_DIR}/Doxyfile
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                    COMMENT "Doxygen: build/docs/html")
endif()

if(VIF_BUILD_TESTS)
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()

# Installed package: headers and libraries (per subdirectory), the vif binary, the rig
# configs under share/vif/config (vifConfig.cmake sets vif_CONFIG_DIR to them).
set(VIF_INSTALL_CONFIG_DIR ${CMAKE_INSTALL_DATADIR}/vif/config)
install(DIRECTORY config/ DESTINATION ${VIF_INSTALL_CONFIG_DIR})
install(EXPORT vifTargets NAMESPACE vif:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vif)
configure_package_config_file(cmake/vifConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/vifConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vif
  PATH_VARS VIF_INSTALL_CONFIG_DIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vifConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vifConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/vifConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vif)
