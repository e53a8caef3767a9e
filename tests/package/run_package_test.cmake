# ctest driver: builds and runs the consumer in the given mode.
#   -DMODE=install|add_subdirectory -DSOURCE_DIR=... -DBUILD_DIR=... -DWORK_DIR=...
#   -DPROJECT_CXX=... -DPROJECT_SANITIZE=ON|OFF
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")
function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGV}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()
# The consumers are built like the project they consume: with its compiler and, when
# it was built with the sanitizers (its installed libraries are then instrumented),
# with the same sanitizers. -DPROJECT_CXX=... -DPROJECT_SANITIZE=ON|OFF.
set(like_project "-DCMAKE_CXX_COMPILER=${PROJECT_CXX}")
if(PROJECT_SANITIZE)
  list(APPEND like_project "-DCMAKE_CXX_FLAGS=-fsanitize=address,undefined -fno-omit-frame-pointer"
       "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined")
endif()
set(gen)
find_program(NINJA ninja)
if(NINJA)
  set(gen -G Ninja)
endif()
if(MODE STREQUAL "install")
  set(prefix "${WORK_DIR}/prefix")
  run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")
  # Relocatable: move the installed tree and use it from its new place.
  file(RENAME "${prefix}" "${WORK_DIR}/moved")
  set(prefix "${WORK_DIR}/moved")
  foreach(f include/magcal/magcal.hpp include/magcal/params_json.hpp include/magcal/version.hpp
            share/magcal/magnetic lib/cmake/magcal/magcalConfig.cmake lib/cmake/magcal/magcalJsonTargets.cmake
            lib/cmake/magcal/magcalConfigVersion.cmake share/pkgconfig/magcal.pc bin/magcal
            lib/libmagcal_precompiled.a lib/libmagcal_precompiled_double.a)
    if(NOT EXISTS "${prefix}/${f}")
      message(FATAL_ERROR "not installed: ${f}")
    endif()
  endforeach()
  # The installed version.hpp names the models where they were installed.
  file(READ "${prefix}/include/magcal/version.hpp" version_hpp)
  string(FIND "${version_hpp}" "#define MAGCAL_MODEL_DIR \"${WORK_DIR}/prefix/share/magcal/magnetic\"" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "installed version.hpp does not name ${WORK_DIR}/prefix/share/magcal/magnetic:\n${version_hpp}")
  endif()
  # Without the json component, with nlohmann_json hidden: magcal alone is found.
  run(${CMAKE_COMMAND} -S "${SOURCE_DIR}/tests/package/consumer" -B "${WORK_DIR}/build" ${gen} ${like_project}
      "-DCMAKE_PREFIX_PATH=${prefix}" -DMAGCAL_CONSUMER_MODE=find_package
      -DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON -DMAGCAL_CONSUMER_NO_JSON=ON)
  # With it: the examples (examples/), built against the moved tree and run by their ctest.
  run(${CMAKE_COMMAND} -S "${SOURCE_DIR}/tests/package/examples" -B "${WORK_DIR}/examples" ${gen} ${like_project}
      "-DCMAKE_PREFIX_PATH=${prefix}" "-DMAGCAL_SOURCE_DIR=${SOURCE_DIR}")
  run(${CMAKE_COMMAND} --build "${WORK_DIR}/examples" -j 2)
  get_filename_component(cmake_bin "${CMAKE_COMMAND}" DIRECTORY)
  execute_process(COMMAND "${cmake_bin}/ctest" --output-on-failure WORKING_DIRECTORY "${WORK_DIR}/examples"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 OR NOT out MATCHES "100% tests passed, 0 tests failed out of 5")
    message(FATAL_ERROR "the examples against the installed package failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
  if(EXISTS "${prefix}/share/magcal/magnetic/wmm2025.wmm")
    run("${prefix}/bin/magcal" field --lat 51.08 --lon -114.13 --alt 1100 --date 2026-06-01)
  endif()
else()
  run(${CMAKE_COMMAND} -S "${SOURCE_DIR}/tests/package/consumer" -B "${WORK_DIR}/build" ${gen} ${like_project}
      "-DMAGCAL_SOURCE_DIR=${SOURCE_DIR}" -DMAGCAL_CONSUMER_MODE=add_subdirectory)
endif()
run(${CMAKE_COMMAND} --build "${WORK_DIR}/build" -j 2)
run("${WORK_DIR}/build/consumer")
run("${WORK_DIR}/build/consumer_noexcept")
if(MODE STREQUAL "install")
  run("${WORK_DIR}/build/consumer_precompiled")
endif()
