# The shared vocabulary: math, camera, wall and tile frusta, wire protocol,
# configuration, camera paths, meshes. Links nothing heavy: no GL, MPI or Asio.
add_library(tessera_common STATIC
  camera.cpp
  camera_fit.cpp
  mesh.cpp
  crease_normals.cpp
  camera_path.cpp
  head_path.cpp
  thumbnail_factor.cpp
  wall.cpp
  protocol.cpp
  image.cpp
  surface_distance.cpp
  color_map.cpp
)
target_include_directories(tessera_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tessera_common
  PUBLIC glm::glm nlohmann_json::nlohmann_json
  PRIVATE tessera_warnings)
target_compile_definitions(tessera_common PUBLIC GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL)
# Normals must come out bit-identical on every path and compiler (a mesh in
# memory and its dataset): no fused multiply-adds.
set_source_files_properties(crease_normals.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
