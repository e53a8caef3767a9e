# One executable per benchmark; each prints a table and the command that made it.
add_executable(bench_monitor bench_monitor.cpp)
target_link_libraries(bench_monitor PRIVATE magcal::magcal magcal_warnings)
