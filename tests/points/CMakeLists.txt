# Point datasets: clustering and representatives against exact values, and
# the builder end to end.
add_executable(test_points pca_clusters_test.cpp point_builder_test.cpp)
target_link_libraries(test_points PRIVATE tessera_points tessera_dataset tessera_input tessera_common
  GTest::gtest_main tessera_warnings)
target_include_directories(test_points PRIVATE ${PROJECT_SOURCE_DIR})
gtest_discover_tests(test_points DISCOVERY_TIMEOUT 60)
