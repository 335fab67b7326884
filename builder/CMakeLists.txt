# The out-of-core dataset builder (issue 3): partition into spill files,
# levels of detail, HLOD, and the tessera-build tool.
find_package(meshoptimizer REQUIRED)

add_library(tessera_builder STATIC
  # the build, a stage a file (dataset_builder.cpp lists them)
  dataset_builder.cpp
  source_pass.cpp
  disk_split.cpp
  memory_split.cpp
  hlod.cpp
  level_errors.cpp
  visibility_stage.cpp
  output_dir.cpp
  append.cpp
  build_plan.cpp
  split_rules.cpp
  cell_cubes.cpp
  task_pool.cpp
  # the algorithms they use
  mesh_triangle_source.cpp
  spill_file.cpp
  fine_cells.cpp
  lod_simplifier.cpp
  level_normals.cpp
  vertex_clustering.cpp
  visibility_coefficients.cpp
)
target_link_libraries(tessera_builder
  PUBLIC tessera_input tessera_dataset
  PRIVATE meshoptimizer::meshoptimizer tessera_render tessera_warnings)

add_executable(tessera-build build_main.cpp)
target_link_libraries(tessera-build PRIVATE tessera_builder tessera_points CLI11::CLI11 tessera_warnings)
