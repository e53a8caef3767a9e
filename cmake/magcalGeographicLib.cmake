# Debian's libgeographiclib-dev ships only a find module (no config package and
# no imported target). Use it and wrap the result in GeographicLib::GeographicLib.
if(NOT TARGET GeographicLib::GeographicLib)
  find_package(GeographicLib CONFIG QUIET)
  if(NOT TARGET GeographicLib::GeographicLib)
    list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
    find_package(GeographicLib MODULE REQUIRED)
    add_library(GeographicLib::GeographicLib UNKNOWN IMPORTED)
    set_target_properties(GeographicLib::GeographicLib PROPERTIES
      IMPORTED_LOCATION "${GeographicLib_LIBRARIES}"
      INTERFACE_INCLUDE_DIRECTORIES "${GeographicLib_INCLUDE_DIRS}")
  endif()
endif()
