# The README's C++ examples, built and run by ctest (each exits non-zero when its
# check fails): here against the source tree, and by tests/package against the
# installed package (tests/package/examples/CMakeLists.txt adds this directory
# after find_package(magcal ... COMPONENTS json)). Uses only magcal::magcal (the
# device build: header-only), magcal::precompiled (the others: the heavy templates
# compiled once, include/magcal/precompiled.hpp), magcal::json and magcal_warnings;
# the log is the quick start's sample.
set(MAGCAL_EXAMPLE_LOG "${CMAKE_CURRENT_SOURCE_DIR}/../data/samples/dangling_walk.csv")

add_executable(example_online_calibrator online_calibrator.cpp)
target_link_libraries(example_online_calibrator PRIVATE magcal::precompiled magcal_warnings)
add_test(NAME example_online_calibrator COMMAND example_online_calibrator)

# (c) the online calibrator with the model field from CachedReferenceField.
add_executable(example_online_field_cache online_field_cache.cpp)
target_link_libraries(example_online_field_cache PRIVATE magcal::precompiled magcal_warnings)
add_test(NAME example_online_field_cache COMMAND example_online_field_cache "${MAGCAL_EXAMPLE_LOG}")

# (d) a device build: no exceptions, float, the field given as numbers.
add_executable(example_device_noexcept device_noexcept.cpp)
target_link_libraries(example_device_noexcept PRIVATE magcal::magcal magcal_warnings)
# -Os, as firmware is usually built (it is also the cheapest of the optimising levels
# to compile: this file instantiates every template it uses, header-only).
target_compile_options(example_device_noexcept PRIVATE -fno-exceptions $<$<NOT:$<CONFIG:Debug>>:-Os>)
add_test(NAME example_device_noexcept COMMAND example_device_noexcept "${MAGCAL_EXAMPLE_LOG}")

# (b) batch fit → params.json, then (a) the navigation loop reads it.
if(TARGET magcal::json)
  set(params "${CMAKE_CURRENT_BINARY_DIR}/example_params.json")
  add_executable(example_batch_fit batch_fit.cpp)
  target_link_libraries(example_batch_fit PRIVATE magcal::json magcal::precompiled magcal_warnings)
  add_test(NAME example_batch_fit COMMAND example_batch_fit "${MAGCAL_EXAMPLE_LOG}" "${params}")
  set_tests_properties(example_batch_fit PROPERTIES FIXTURES_SETUP example_params)
  add_executable(example_heading_loop heading_loop.cpp)
  target_link_libraries(example_heading_loop PRIVATE magcal::json magcal_warnings)
  add_test(NAME example_heading_loop COMMAND example_heading_loop "${params}" "${MAGCAL_EXAMPLE_LOG}")
  set_tests_properties(example_heading_loop PROPERTIES FIXTURES_REQUIRED example_params)
endif()
