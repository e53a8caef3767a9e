# libFuzzer targets for the CLI's input readers (scripts/fuzz.sh builds and runs
# them). Configure with clang and -DMAGCAL_FUZZ=ON. Only the I/O sources the
# targets need are compiled (instrumented), not the whole CLI library.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MAGCAL_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
find_package(CLI11 REQUIRED CONFIG)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)

set(MAGCAL_APP_DIR "${PROJECT_SOURCE_DIR}/apps/magcal")
set(MAGCAL_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)

# The readers, instrumented for coverage (-fsanitize=fuzzer on objects links no main).
add_library(magcal_fuzz_io STATIC
  "${MAGCAL_APP_DIR}/csv_reader.cpp" "${MAGCAL_APP_DIR}/log_reader.cpp" "${MAGCAL_APP_DIR}/export_hint.cpp"
  "${MAGCAL_APP_DIR}/log_options.cpp" "${MAGCAL_APP_DIR}/params_json.cpp"
  "${MAGCAL_APP_DIR}/atomic_output.cpp" "${MAGCAL_APP_DIR}/progress.cpp")
target_include_directories(magcal_fuzz_io PUBLIC "${MAGCAL_APP_DIR}")
target_link_libraries(magcal_fuzz_io PUBLIC magcal::magcal magcal::json CLI11::CLI11 nlohmann_json::nlohmann_json
                      PRIVATE magcal_warnings)
target_compile_options(magcal_fuzz_io PUBLIC ${MAGCAL_FUZZ_FLAGS})
target_link_options(magcal_fuzz_io PUBLIC -fsanitize=fuzzer,address,undefined)

foreach(target fuzz_csv_reader fuzz_params)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE magcal_fuzz_io magcal_warnings)
endforeach()
