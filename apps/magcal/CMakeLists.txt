# The magcal CLI: a thin layer over the library (one cmd_<name>.{hpp,cpp} pair per
# subcommand, plus shared I/O). Everything but main.cpp goes into a static
# library so the tests can call the CLI's I/O code directly.
file(GLOB MAGCAL_APP_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
list(REMOVE_ITEM MAGCAL_APP_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/main.cpp")
find_package(CLI11 REQUIRED CONFIG)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)  # also makes magcal::json (top level)
find_package(Threads REQUIRED)

add_library(magcal_app STATIC ${MAGCAL_APP_SOURCES} "${CMAKE_CURRENT_SOURCE_DIR}/errors.hpp")
target_include_directories(magcal_app PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
# A unity build in batches of eight: CLI11, nlohmann/json, Eigen and GeographicLib
# are parsed and instantiated once per batch, not once per file (docs/performance.md,
# compile time). File-local helpers therefore need names unique across the CLI.
set_target_properties(magcal_app PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
target_link_libraries(magcal_app PUBLIC magcal_precompiled_double magcal::json CLI11::CLI11 nlohmann_json::nlohmann_json
                      Threads::Threads PRIVATE magcal_warnings)
# MAGCAL_VERSION comes from <magcal/version.hpp>.
target_compile_definitions(magcal_app PUBLIC
  MAGCAL_SOURCE_DATA_DIR="${MAGCAL_SOURCE_DATA_DIR}"
  MAGCAL_RELATIVE_DATA_DIR="${MAGCAL_INSTALL_DATADIR}")

add_executable(magcal_cli main.cpp)
# build/bin/magcal: a path the README and the quick start can name. The
# project's (not the top level's) binary dir: under add_subdirectory it stays
# inside magcal's own build tree.
set_target_properties(magcal_cli PROPERTIES OUTPUT_NAME magcal
                      RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
target_link_libraries(magcal_cli PRIVATE magcal_app magcal_warnings)
install(TARGETS magcal_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
