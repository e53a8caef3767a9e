# A minimal consumer of magcal, built by ctest three ways: against the installed
# package (find_package), through add_subdirectory, and math-only with
# -fno-exceptions (embedded use).
cmake_minimum_required(VERSION 3.16)
project(magcal_consumer LANGUAGES CXX)
set(MAGCAL_CONSUMER_MODE "find_package" CACHE STRING "find_package | add_subdirectory")
if(MAGCAL_CONSUMER_MODE STREQUAL "add_subdirectory")
  add_subdirectory("${MAGCAL_SOURCE_DIR}" magcal EXCLUDE_FROM_ALL)
else()
  find_package(magcal 0.1 CONFIG REQUIRED)
endif()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE magcal::magcal)
add_executable(consumer_noexcept main_noexcept.cpp)
target_link_libraries(consumer_noexcept PRIVATE magcal::magcal)
target_compile_options(consumer_noexcept PRIVATE -fno-exceptions -Wall -Wextra -Werror)
