# The magcal CLI: a thin layer over the library (one file pair per subcommand).
file(GLOB MAGCAL_APP_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_executable(magcal_cli ${MAGCAL_APP_SOURCES})
set_target_properties(magcal_cli PROPERTIES OUTPUT_NAME magcal)
target_include_directories(magcal_cli PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
find_package(CLI11 REQUIRED CONFIG)
find_package(nlohmann_json 3.2 REQUIRED CONFIG)
find_package(Threads REQUIRED)
target_link_libraries(magcal_cli PRIVATE magcal::magcal magcal_warnings CLI11::CLI11
                      nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(magcal_cli PRIVATE
  MAGCAL_VERSION="${PROJECT_VERSION}"
  MAGCAL_SOURCE_DATA_DIR="${MAGCAL_SOURCE_DATA_DIR}"
  MAGCAL_RELATIVE_DATA_DIR="${MAGCAL_INSTALL_DATADIR}")
install(TARGETS magcal_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
