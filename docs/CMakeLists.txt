# API reference (Doxygen) of the public headers include/magcal/*.hpp.
#   cmake --build build --target magcal_docs    -> build/docs/api/html/index.html
# The ctest test api_docs_complete runs doxygen with the same settings and fails
# on any warning (an undocumented public entity or parameter, a broken reference).
find_package(Doxygen)
if(NOT DOXYGEN_FOUND)
  message(STATUS "magcal: doxygen not found: no magcal_docs target and no api_docs_complete test "
                 "(install doxygen, e.g. scripts/deps.sh)")
  return()
endif()

# The documentation build.
set(MAGCAL_DOCS_OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}/api")
configure_file(Doxyfile.in "${CMAKE_CURRENT_BINARY_DIR}/Doxyfile" @ONLY)
file(GLOB MAGCAL_PUBLIC_HEADERS CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/include/magcal/*.hpp")
add_custom_target(magcal_docs
  COMMAND ${CMAKE_COMMAND} -E make_directory "${MAGCAL_DOCS_OUTPUT_DIR}"
  COMMAND Doxygen::doxygen "${CMAKE_CURRENT_BINARY_DIR}/Doxyfile"
  WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}"
  DEPENDS "${CMAKE_CURRENT_BINARY_DIR}/Doxyfile" mainpage.md ${MAGCAL_PUBLIC_HEADERS}
  COMMENT "Doxygen: API reference in ${MAGCAL_DOCS_OUTPUT_DIR}/html/index.html"
  VERBATIM)

# The completeness test: its own output directory, so that it never races the
# magcal_docs target.
if(MAGCAL_BUILD_TESTS)
  set(MAGCAL_DOCS_OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}/api_test")
  configure_file(Doxyfile.in "${CMAKE_CURRENT_BINARY_DIR}/Doxyfile.test" @ONLY)
  add_test(NAME api_docs_complete
           COMMAND ${CMAKE_COMMAND} -DDOXYGEN=$<TARGET_FILE:Doxygen::doxygen>
                   -DDOXYFILE=${CMAKE_CURRENT_BINARY_DIR}/Doxyfile.test
                   -DOUTPUT_DIR=${MAGCAL_DOCS_OUTPUT_DIR}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_api_docs.cmake)
endif()
