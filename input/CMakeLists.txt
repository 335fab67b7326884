# Inputs: mesh readers (OBJ, PLY, STL), streaming triangle sources, point
# sources (PLY point clouds, HDF5 snapshots) and the built-in scene and point
# generators.
find_package(HDF5 REQUIRED COMPONENTS C)

add_library(tessera_input STATIC
  file_reader.cpp
  vertex_store.cpp
  mesh_assembly.cpp
  obj_reader.cpp
  ply_reader.cpp
  stl_reader.cpp
  source_files.cpp
  normal_table.cpp
  isosurface_generator.cpp
  source_plant.cpp
  mesh_reader.cpp
  plant_builder.cpp
  plant_generator.cpp
  scene_source.cpp
  point_generators.cpp
  hdf5_point_source.cpp
)
target_link_libraries(tessera_input PUBLIC tessera_common PRIVATE CLI11::CLI11 HDF5::HDF5 tessera_warnings)
# The plant and the isosurface must come out bit-identical everywhere: no fused multiply-adds
# (clang contracts a*b+c by default, and so does GCC outside ISO mode).
set_source_files_properties(plant_builder.cpp plant_generator.cpp isosurface_generator.cpp point_generators.cpp PROPERTIES
  COMPILE_OPTIONS -ffp-contract=off)
