cmake_minimum_required(VERSION 3.16)
project(magcal VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Fast magnetometer calibration with little space coverage")

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

# Only build apps/tests/benchmarks when magcal is the top-level project, so
# that add_subdirectory(magcal) in a consumer gets just the library target.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(MAGCAL_IS_TOP_LEVEL ON)
else()
  set(MAGCAL_IS_TOP_LEVEL OFF)
endif()

option(MAGCAL_BUILD_APPS "Build the magcal command-line tool" ${MAGCAL_IS_TOP_LEVEL})
option(MAGCAL_BUILD_TESTS "Build the test suite" ${MAGCAL_IS_TOP_LEVEL})
option(MAGCAL_BUILD_BENCH "Build the benchmarks" ${MAGCAL_IS_TOP_LEVEL})
option(MAGCAL_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
include(magcalGeographicLib)   # provides GeographicLib::GeographicLib

# ---- the header-only library -------------------------------------------------
add_library(magcal INTERFACE)
add_library(magcal::magcal ALIAS magcal)
target_compile_features(magcal INTERFACE cxx_std_17)
target_include_directories(magcal INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(magcal INTERFACE Eigen3::Eigen GeographicLib::GeographicLib)

# Warnings (as errors) for the project's own targets only, never global flags.
add_library(magcal_warnings INTERFACE)
target_compile_options(magcal_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror>)
if(MAGCAL_SANITIZE)
  target_compile_options(magcal_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(magcal_warnings INTERFACE -fsanitize=address,undefined)
endif()

# ---- the precompiled instances (optional) --------------------------------------
# magcal::precompiled: the float and double instances of the calibration fit, the
# quality checks and verdict, the environment monitor and the online calibrator,
# compiled once (include/magcal/precompiled.hpp). Linking it defines
# MAGCAL_PRECOMPILED: a file that includes the headers then takes those instances
# from the library instead of compiling them (docs/performance.md, compile time).
add_library(magcal_precompiled_double STATIC src/fit_double.cpp src/verdict_double.cpp src/online_double.cpp)
add_library(magcal_precompiled STATIC src/fit_float.cpp src/verdict_float.cpp src/online_float.cpp)
add_library(magcal::precompiled ALIAS magcal_precompiled)
# The double half alone (the CLI's: it builds only what it needs).
add_library(magcal::precompiled_double ALIAS magcal_precompiled_double)
set_target_properties(magcal_precompiled_double PROPERTIES EXPORT_NAME precompiled_double POSITION_INDEPENDENT_CODE ON)
set_target_properties(magcal_precompiled PROPERTIES EXPORT_NAME precompiled POSITION_INDEPENDENT_CODE ON)
target_compile_definitions(magcal_precompiled_double PUBLIC MAGCAL_PRECOMPILED)
target_link_libraries(magcal_precompiled_double PUBLIC magcal PRIVATE $<BUILD_INTERFACE:magcal_warnings>)
target_link_libraries(magcal_precompiled PUBLIC magcal_precompiled_double PRIVATE $<BUILD_INTERFACE:magcal_warnings>)

# Where the model files live: the installed data dir, and the source tree's
# data/ for binaries run from the build tree.
set(MAGCAL_INSTALL_DATADIR "${CMAKE_INSTALL_DATADIR}/magcal")
set(MAGCAL_INSTALL_MODELDIR "${MAGCAL_INSTALL_DATADIR}/magnetic")
set(MAGCAL_SOURCE_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")

# magcal/version.hpp (MAGCAL_VERSION, MAGCAL_MODEL_DIR): the build tree's copy
# names the source tree's models; the installed copy is made at install time
# with the real prefix (cmake --install --prefix P), see the install section.
set(MAGCAL_MODEL_DIR_VALUE "${MAGCAL_SOURCE_DATA_DIR}/magnetic")
configure_file(cmake/version.hpp.in "${PROJECT_BINARY_DIR}/include/magcal/version.hpp" @ONLY)
set(MAGCAL_MODEL_DIR_VALUE "@MAGCAL_MODEL_DIR_VALUE@")  # kept for the install step
configure_file(cmake/version.hpp.in "${PROJECT_BINARY_DIR}/version.hpp.install.in" @ONLY)
target_include_directories(magcal INTERFACE $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)
if(NOT MAGCAL_IS_TOP_LEVEL)
  # add_subdirectory(magcal): the same variable the installed package sets.
  set(magcal_MODEL_DIR "${MAGCAL_SOURCE_DATA_DIR}/magnetic" PARENT_SCOPE)
endif()

# The optional params.json component (include/magcal/params_json.hpp), only
# where nlohmann_json is found: magcal::magcal itself never needs it.
find_package(nlohmann_json 3.11 CONFIG QUIET)
if(nlohmann_json_FOUND)
  add_library(magcal_json INTERFACE)
  add_library(magcal::json ALIAS magcal_json)
  set_target_properties(magcal_json PROPERTIES EXPORT_NAME json)
  target_link_libraries(magcal_json INTERFACE magcal nlohmann_json::nlohmann_json)
else()
  message(STATUS "magcal: nlohmann_json >= 3.11 not found: no magcal::json component")
endif()

if(MAGCAL_BUILD_APPS)
  add_subdirectory(apps/magcal)
endif()

if(MAGCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(examples)
endif()

# API reference: target magcal_docs and (with the tests) the ctest test
# api_docs_complete, only when doxygen is found (docs/CMakeLists.txt).
if(MAGCAL_IS_TOP_LEVEL)
  add_subdirectory(docs)
endif()

if(MAGCAL_FUZZ)
  add_subdirectory(fuzz)
endif()

if(MAGCAL_BUILD_BENCH AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt")
  add_subdirectory(bench)
endif()

# ---- install: headers, model data, CMake package -----------------------------
install(DIRECTORY include/magcal DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY data/magnetic DESTINATION ${MAGCAL_INSTALL_DATADIR})
install(CODE "
  set(MAGCAL_MODEL_DIR_VALUE \"\${CMAKE_INSTALL_PREFIX}/${MAGCAL_INSTALL_MODELDIR}\")
  configure_file(\"${PROJECT_BINARY_DIR}/version.hpp.install.in\" \"${PROJECT_BINARY_DIR}/install/magcal/version.hpp\" @ONLY)
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_INCLUDEDIR}/magcal\" TYPE FILE
       FILES \"${PROJECT_BINARY_DIR}/install/magcal/version.hpp\")")
install(TARGETS magcal magcal_precompiled_double magcal_precompiled EXPORT magcalTargets)
install(EXPORT magcalTargets NAMESPACE magcal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal)
if(TARGET magcal_json)
  install(TARGETS magcal_json EXPORT magcalJsonTargets)
  install(EXPORT magcalJsonTargets NAMESPACE magcal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal)
endif()
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/magcalConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/magcalConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal
  PATH_VARS MAGCAL_INSTALL_MODELDIR)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/magcalConfigVersion.cmake"
  COMPATIBILITY SameMajorVersion)
configure_file(cmake/magcal.pc.in "${CMAKE_CURRENT_BINARY_DIR}/magcal.pc" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/magcal.pc" DESTINATION ${CMAKE_INSTALL_DATADIR}/pkgconfig)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/magcalConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/magcalConfigVersion.cmake"
              cmake/magcalGeographicLib.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal)
