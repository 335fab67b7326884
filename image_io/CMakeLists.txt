# Image files and comparison through OpenImageIO: kept out of tessera_common so
# that the vocabulary library stays light.
find_package(OpenImageIO REQUIRED)
# Debian's OpenImageIO target lists /usr/include/opencv4, which is not
# installed; the real headers live under /usr/include.
set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "/usr/include")
if(TARGET OpenImageIO::OpenImageIO_Util)
  set_target_properties(OpenImageIO::OpenImageIO_Util PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "/usr/include")
endif()
add_library(tessera_image_io STATIC image_io.cpp)
target_link_libraries(tessera_image_io
  PUBLIC tessera_common
  PRIVATE OpenImageIO::OpenImageIO tessera_warnings)
