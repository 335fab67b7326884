# Readers (OBJ, PLY, STL), streaming sources, the generators and the scene
# command line.
add_executable(test_input
  obj_reader_test.cpp
  ply_reader_test.cpp
  mesh_reader_test.cpp
  plant_generator_test.cpp
  reader_robustness_test.cpp
  scene_source_test.cpp
  file_sources_test.cpp
  generator_sources_test.cpp
  vertex_store_test.cpp
  normal_sources_test.cpp
  point_sources_test.cpp
  hdf5_points_test.cpp
)
# The HDF5 tests write their snapshots with libhdf5 itself.
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(test_input PRIVATE tessera_input CLI11::CLI11 HDF5::HDF5 GTest::gtest_main tessera_warnings)
# The real models live beside the checkout; the tests skip when they are absent.
target_compile_definitions(test_input PRIVATE
  TESSERA_MODELS_DIR="${PROJECT_SOURCE_DIR}/../shared/data/models")
gtest_discover_tests(test_input DISCOVERY_TIMEOUT 60)
