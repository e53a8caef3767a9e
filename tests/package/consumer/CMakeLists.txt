# A minimal consumer of magcal, built by ctest three ways: against the installed
# package (find_package), through add_subdirectory, and math-only with
# -fno-exceptions (embedded use).
cmake_minimum_required(VERSION 3.16)
project(magcal_consumer LANGUAGES CXX)
set(MAGCAL_CONSUMER_MODE "find_package" CACHE STRING "find_package | add_subdirectory")
option(MAGCAL_CONSUMER_NO_JSON "nlohmann_json is hidden (CMAKE_DISABLE_FIND_PACKAGE_nlohmann_json)" OFF)
if(MAGCAL_CONSUMER_MODE STREQUAL "add_subdirectory")
  add_subdirectory("${MAGCAL_SOURCE_DIR}" magcal EXCLUDE_FROM_ALL)
else()
  # Without the json component: nlohmann_json is neither needed nor looked for.
  find_package(magcal 0.1 CONFIG REQUIRED)
  if(TARGET magcal::json)
    message(FATAL_ERROR "magcal::json defined without COMPONENTS json")
  endif()
  if(MAGCAL_CONSUMER_NO_JSON)
    # Asking for the component now must fail cleanly (not REQUIRED: no error).
    find_package(magcal 0.1 CONFIG QUIET COMPONENTS json)
    if(magcal_FOUND OR magcal_json_FOUND OR TARGET magcal::json)
      message(FATAL_ERROR "find_package(magcal COMPONENTS json) succeeded without nlohmann_json")
    endif()
    message(STATUS "magcal component json reported missing: ${magcal_NOT_FOUND_MESSAGE}")
  endif()
endif()
# The installed models, exported by the package (and by add_subdirectory).
if(NOT EXISTS "${magcal_MODEL_DIR}/wmm2025.wmm")
  message(FATAL_ERROR "magcal_MODEL_DIR '${magcal_MODEL_DIR}' has no wmm2025.wmm")
endif()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE magcal::magcal)
add_executable(consumer_noexcept main_noexcept.cpp)
target_link_libraries(consumer_noexcept PRIVATE magcal::magcal)
target_compile_options(consumer_noexcept PRIVATE -fno-exceptions -Wall -Wextra -Werror)
if(NOT MAGCAL_CONSUMER_MODE STREQUAL "add_subdirectory")
  # The same consumer with the installed precompiled instances (magcal::precompiled,
  # include/magcal/precompiled.hpp). Not under add_subdirectory: there the
  # instances would be compiled here first.
  add_executable(consumer_precompiled main.cpp)
  target_link_libraries(consumer_precompiled PRIVATE magcal::precompiled)
endif()
