# The dataset format: stored bytes, round trips, rejection of hostile files,
# atomic publishing, and a mutation fuzzer over the hierarchy and payloads.
find_package(meshoptimizer REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)  # the fuzzer re-seals the files it mutates
add_executable(test_dataset
  dataset_test_util.cpp
  hierarchy_format_test.cpp
  dataset_roundtrip_test.cpp
  dataset_rejection_test.cpp
  dataset_fuzz_test.cpp
  octree_cells_test.cpp
  point_dataset_test.cpp
)
target_link_libraries(test_dataset PRIVATE
  tessera_dataset tessera_input meshoptimizer::meshoptimizer PkgConfig::XXHASH GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_dataset DISCOVERY_TIMEOUT 60)
