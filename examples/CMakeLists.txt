# The README's examples: built and run by ctest (added only with MAGCAL_BUILD_TESTS).
add_executable(example_online_calibrator online_calibrator.cpp)
target_link_libraries(example_online_calibrator PRIVATE magcal::magcal magcal_warnings)
add_test(NAME example_online_calibrator COMMAND example_online_calibrator)
