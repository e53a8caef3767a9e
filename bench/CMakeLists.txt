# One executable per benchmark; each prints a table and the command that made it.
add_executable(bench_monitor bench_monitor.cpp)
target_link_libraries(bench_monitor PRIVATE magcal::magcal magcal_warnings)

add_executable(bench_field_cache bench_field_cache.cpp)
target_link_libraries(bench_field_cache PRIVATE magcal::magcal magcal_warnings)

if(TARGET magcal_app)
  add_executable(bench_csv_throughput csv_throughput.cpp)
  target_link_libraries(bench_csv_throughput PRIVATE magcal_app magcal_warnings)
endif()
