# One Catch2 executable for the library and CLI tests; each TEST_CASE becomes a
# ctest test. Files are tests/test_<header>.cpp mirroring include/magcal/ and
# tests/cli/test_cli_<command>.cpp running the built binary.
find_package(Catch2 2 REQUIRED CONFIG)
include(Catch)
file(GLOB MAGCAL_TEST_SOURCES CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/cli/test_*.cpp")
# Every other file to each of the two unity batches below: in name order the CLI
# tests (which run the binary, cheap to compile) would fill one batch and the
# library tests the other, which then took twice as long (the wall time waits for it).
list(SORT MAGCAL_TEST_SOURCES)
set(MAGCAL_TEST_EVEN "")
set(MAGCAL_TEST_ODD "")
set(MAGCAL_TEST_INDEX 0)
foreach(f IN LISTS MAGCAL_TEST_SOURCES)
  math(EXPR MAGCAL_TEST_PARITY "${MAGCAL_TEST_INDEX} % 2")
  if(MAGCAL_TEST_PARITY)
    list(APPEND MAGCAL_TEST_ODD "${f}")
  else()
    list(APPEND MAGCAL_TEST_EVEN "${f}")
  endif()
  math(EXPR MAGCAL_TEST_INDEX "${MAGCAL_TEST_INDEX} + 1")
endforeach()
set(MAGCAL_TEST_SOURCES ${MAGCAL_TEST_EVEN} ${MAGCAL_TEST_ODD})
# Catch2's own main is third-party code: build it without the project's -Werror
# (GCC 12 warns inside <regex> under the sanitizer flags), but with the
# sanitizers, so the whole executable is instrumented. It is the test runner,
# not code under test, so it is compiled without optimisation: at -O2 it is
# the costliest file of the build (minutes; much more under the sanitizers).
add_library(magcal_catch_main OBJECT main.cpp)
target_link_libraries(magcal_catch_main PRIVATE Catch2::Catch2)
target_compile_options(magcal_catch_main PRIVATE -O0)
# C++17 like the tests (clang defaults to C++14): Catch2 then compiles its
# std::string_view support into the main, which the tests link against.
target_compile_features(magcal_catch_main PRIVATE cxx_std_17)
if(MAGCAL_SANITIZE)
  target_compile_options(magcal_catch_main PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
endif()
add_executable(magcal_tests $<TARGET_OBJECTS:magcal_catch_main> ${MAGCAL_TEST_SOURCES})
# Compile cost (docs/performance.md, compile time): the test files are built in
# two batches, one per core of the 2-core reference machine (a unity build:
# Catch2, Eigen and magcal are parsed and their templates instantiated once per
# batch, not once per file), and at -O1: the code under test is the library, whose
# instances (magcal::precompiled) and CLI keep the build type's optimisation; the
# tests' own code needs no -O3. test_alloc_counter replaces operator new: it stays
# its own file.
list(LENGTH MAGCAL_TEST_SOURCES MAGCAL_TEST_COUNT)
math(EXPR MAGCAL_TEST_BATCH "(${MAGCAL_TEST_COUNT} + 1) / 2")
set_target_properties(magcal_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${MAGCAL_TEST_BATCH})
target_compile_options(magcal_tests PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O1>)
set_source_files_properties(test_alloc_counter.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
target_link_libraries(magcal_tests PRIVATE magcal::precompiled magcal_warnings Catch2::Catch2)
if(TARGET magcal_app)
  target_link_libraries(magcal_tests PRIVATE magcal_app)
endif()
target_include_directories(magcal_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
get_filename_component(MAGCAL_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
target_compile_definitions(magcal_tests PRIVATE
  MAGCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MAGCAL_SHARED_DIR="${MAGCAL_SHARED_DIR}"
  MAGCAL_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  $<$<TARGET_EXISTS:magcal_cli>:MAGCAL_CLI="$<TARGET_FILE:magcal_cli>">)
if(TARGET magcal_cli)
  add_dependencies(magcal_tests magcal_cli)
endif()
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/tmp")
catch_discover_tests(magcal_tests)

# Consumers of the package, built by ctest: installed (find_package, relocated
# prefix), add_subdirectory, and math-only with -fno-exceptions.
if(TARGET magcal_cli)
  foreach(mode install add_subdirectory)
    add_test(NAME package_consumer_${mode}
             COMMAND ${CMAKE_COMMAND} -DMODE=${mode} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                     -DBUILD_DIR=${PROJECT_BINARY_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_${mode}
                     -DPROJECT_CXX=${CMAKE_CXX_COMPILER} -DPROJECT_SANITIZE=${MAGCAL_SANITIZE}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run_package_test.cmake)
  endforeach()
  set_tests_properties(package_consumer_install PROPERTIES RESOURCE_LOCK cmake_install)
endif()

# The params files `magcal calibrate` writes (passed, --force rejected, every
# --fit kind) validated against docs/params.schema.json by a real JSON Schema
# validator (python3-jsonschema), plus negative cases the schema must reject.
# Exit 77 (skipped) when python3-jsonschema is not installed.
if(TARGET magcal_cli)
  find_package(Python3 COMPONENTS Interpreter)
  if(Python3_Interpreter_FOUND)
    add_test(NAME params_schema_valid
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/validate_params_schema.py
                     --cli $<TARGET_FILE:magcal_cli>
                     --schema ${PROJECT_SOURCE_DIR}/docs/params.schema.json
                     --work ${CMAKE_CURRENT_BINARY_DIR}/tmp/params_schema)
    set_tests_properties(params_schema_valid PROPERTIES SKIP_RETURN_CODE 77)
  else()
    message(STATUS "magcal: no Python 3 interpreter: test params_schema_valid not added")
  endif()
endif()
