# Inputs: mesh readers (OBJ, PLY) and the built-in scene generators.
add_library(tessera_input STATIC
  obj_reader.cpp
  ply_reader.cpp
  mesh_reader.cpp
  plant_generator.cpp
  scene_source.cpp
)
target_link_libraries(tessera_input PUBLIC tessera_common PRIVATE CLI11::CLI11 tessera_warnings)
