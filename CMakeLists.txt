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

# Where the model files live: the installed data dir, and the source tree's
# data/ for binaries run from the build tree.
set(MAGCAL_INSTALL_DATADIR "${CMAKE_INSTALL_DATADIR}/magcal")
set(MAGCAL_SOURCE_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")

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
install(TARGETS magcal EXPORT magcalTargets)
install(EXPORT magcalTargets NAMESPACE magcal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/magcalConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/magcalConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/magcalConfigVersion.cmake"
  COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
configure_file(cmake/magcal.pc.in "${CMAKE_CURRENT_BINARY_DIR}/magcal.pc" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/magcal.pc" DESTINATION ${CMAKE_INSTALL_DATADIR}/pkgconfig)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/magcalConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/magcalConfigVersion.cmake"
              cmake/magcalGeographicLib.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal)
