# One executable per benchmark; each prints a table and the command that made it.
add_executable(bench_monitor bench_monitor.cpp)
target_link_libraries(bench_monitor PRIVATE magcal::magcal magcal_warnings)

# Google Benchmark targets (built only when the library is installed).
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bench_online bench_online.cpp)
  target_link_libraries(bench_online PRIVATE magcal::magcal magcal_warnings benchmark::benchmark)
  target_compile_definitions(bench_online PRIVATE MAGCAL_BENCH_DATA_DIR="${MAGCAL_SOURCE_DATA_DIR}")
endif()
