# The out-of-core dataset builder (issue 3): partition into spill files,
# levels of detail, HLOD, and the tessera-build tool.
find_package(meshoptimizer REQUIRED)

add_library(tessera_builder STATIC
  mesh_triangle_source.cpp
  spill_file.cpp
  lod_simplifier.cpp
  level_normals.cpp
  vertex_clustering.cpp
  dataset_builder.cpp
  task_pool.cpp
  split_rules.cpp
  build_plan.cpp
  output_dir.cpp
  disk_split.cpp
  memory_split.cpp
  fine_cells.cpp
  visibility_coefficients.cpp
)
target_link_libraries(tessera_builder
  PUBLIC tessera_input tessera_dataset
  PRIVATE meshoptimizer::meshoptimizer tessera_render tessera_warnings)

add_executable(tessera-build build_main.cpp)
target_link_libraries(tessera-build PRIVATE tessera_builder CLI11::CLI11 tessera_warnings)
