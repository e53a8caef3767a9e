# One executable per benchmark; each prints a table and the command that made it.
add_executable(bench_monitor bench_monitor.cpp)
target_link_libraries(bench_monitor PRIVATE magcal::precompiled magcal_warnings)

add_executable(bench_field_cache bench_field_cache.cpp)
target_link_libraries(bench_field_cache PRIVATE magcal::precompiled magcal_warnings)

if(TARGET magcal_app)
  add_executable(bench_csv_throughput csv_throughput.cpp)
  target_link_libraries(bench_csv_throughput PRIVATE magcal_app magcal_warnings)
  # The parse-only floor of bench/pipeline.py (scripts/bench_pipeline.sh).
  add_executable(bench_parse_only parse_only.cpp)
  target_link_libraries(bench_parse_only PRIVATE magcal_app magcal_warnings)
endif()

# Accuracy: heading error after calibration on a different (validation) walk.
find_package(Threads REQUIRED)
add_executable(bench_accuracy bench_accuracy.cpp)
target_link_libraries(bench_accuracy PRIVATE magcal::precompiled magcal_warnings Threads::Threads)
target_compile_definitions(bench_accuracy PRIVATE MAGCAL_SOURCE_DATA_DIR="${MAGCAL_SOURCE_DATA_DIR}")
if(MAGCAL_BUILD_TESTS)
  # Smoke run only (checks that it runs; no accuracy or timing thresholds).
  add_test(NAME bench_accuracy_quick COMMAND bench_accuracy --quick)
endif()

# The reference tilt-noise estimate with tilt noise and with unequal axis noise.
add_executable(bench_tilt_estimate bench_tilt_estimate.cpp)
target_link_libraries(bench_tilt_estimate PRIVATE magcal::precompiled magcal_warnings)

# Google Benchmark targets (built only when the library is installed).
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bench_online bench_online.cpp)
  target_link_libraries(bench_online PRIVATE magcal::precompiled magcal_warnings benchmark::benchmark)
  target_compile_definitions(bench_online PRIVATE MAGCAL_BENCH_DATA_DIR="${MAGCAL_SOURCE_DATA_DIR}")
endif()
