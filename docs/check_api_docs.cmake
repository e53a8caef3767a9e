# Runs doxygen on the public headers and fails on any warning; run by the ctest
# test api_docs_complete (docs/CMakeLists.txt).
#   cmake -DDOXYGEN=... -DDOXYFILE=... -DOUTPUT_DIR=... -P check_api_docs.cmake
# The Doxyfile writes warnings to OUTPUT_DIR/doxygen-warnings.txt and sets
# WARN_AS_ERROR = FAIL_ON_WARNINGS; both the exit code and the log are checked,
# and the warnings are printed so that the test output names each file:line.
foreach(v DOXYGEN DOXYFILE OUTPUT_DIR)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "check_api_docs.cmake: -D${v}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE "${OUTPUT_DIR}")
file(MAKE_DIRECTORY "${OUTPUT_DIR}")
execute_process(COMMAND "${DOXYGEN}" "${DOXYFILE}"
                WORKING_DIRECTORY "${OUTPUT_DIR}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(log "${OUTPUT_DIR}/doxygen-warnings.txt")
set(warnings "")
if(EXISTS "${log}")
  file(READ "${log}" warnings)
  string(STRIP "${warnings}" warnings)
endif()
if(NOT rc EQUAL 0 OR NOT warnings STREQUAL "")
  message("${out}${err}")
  message("${warnings}")
  string(REGEX MATCHALL "[^\n]+: (warning|error): " lines "${warnings}\n")
  list(LENGTH lines n)
  message(FATAL_ERROR "api_docs_complete: doxygen exited ${rc} with ${n} warning(s) above: document every "
                      "public entity and parameter (///, ///< or @param), or move it into namespace detail")
endif()
if(NOT EXISTS "${OUTPUT_DIR}/html/index.html")
  message(FATAL_ERROR "api_docs_complete: doxygen wrote no ${OUTPUT_DIR}/html/index.html")
endif()
message(STATUS "api_docs_complete: doxygen reported no warnings")
