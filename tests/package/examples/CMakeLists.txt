# The examples (examples/) built and run against the installed package with its
# json component: find_package(magcal CONFIG REQUIRED COMPONENTS json).
cmake_minimum_required(VERSION 3.16)
project(magcal_examples LANGUAGES CXX)
find_package(magcal 0.1 CONFIG REQUIRED COMPONENTS json)
if(NOT TARGET magcal::json OR NOT magcal_json_FOUND)
  message(FATAL_ERROR "find_package(magcal COMPONENTS json) gave no magcal::json")
endif()
add_library(magcal_warnings INTERFACE)  # the examples' CMakeLists expects it (the project's own warnings)
target_compile_options(magcal_warnings INTERFACE -Wall -Wextra -Wconversion -Werror)
enable_testing()
add_subdirectory("${MAGCAL_SOURCE_DIR}/examples" examples)
