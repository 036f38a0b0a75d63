# Finds the OpenCV component libraries installed by Debian's per-component -dev packages
# (libopencv-core-dev, libopencv-imgproc-dev, ...), which ship no CMake package file, and makes
# imported targets OpenCV::<component>.
find_path(OpenCVParts_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
foreach(component ${OpenCVParts_FIND_COMPONENTS})
  find_library(OpenCVParts_${component}_LIBRARY opencv_${component})
  if(OpenCVParts_INCLUDE_DIR AND OpenCVParts_${component}_LIBRARY AND NOT TARGET OpenCV::${component})
    add_library(OpenCV::${component} UNKNOWN IMPORTED)
    set_target_properties(OpenCV::${component} PROPERTIES
      IMPORTED_LOCATION ${OpenCVParts_${component}_LIBRARY}
      INTERFACE_INCLUDE_DIRECTORIES ${OpenCVParts_INCLUDE_DIR})
  endif()
  list(APPEND OpenCVParts_REQUIRED_VARS OpenCVParts_${component}_LIBRARY)
endforeach()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(OpenCVParts REQUIRED_VARS OpenCVParts_INCLUDE_DIR ${OpenCVParts_REQUIRED_VARS})
