# The shared vocabulary: math, camera, wall and tile frusta, wire protocol,
# configuration, camera paths, meshes. Links nothing heavy: no GL, MPI or Asio.
add_library(tessera_common STATIC
  camera.cpp
  camera_fit.cpp
  mesh.cpp
  crease_normals.cpp
  camera_path.cpp
  thumbnail_factor.cpp
  wall.cpp
  protocol.cpp
  image.cpp
)
target_include_directories(tessera_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tessera_common
  PUBLIC glm::glm nlohmann_json::nlohmann_json
  PRIVATE tessera_warnings)
target_compile_definitions(tessera_common PUBLIC GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL)
# Normals must come out bit-identical on every path and compiler (a mesh in
# memory and its dataset): no fused multiply-adds.
set_source_files_properties(crease_normals.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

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
if(TESSERA_PARTS STREQUAL "all")  # the client reads no dataset
  add_subdirectory(dataset)
endif()
