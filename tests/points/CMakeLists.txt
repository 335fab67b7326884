# Point datasets: clustering and representatives against exact values.
add_executable(test_points pca_clusters_test.cpp)
target_link_libraries(test_points PRIVATE tessera_points tessera_common GTest::gtest_main tessera_warnings)
target_include_directories(test_points PRIVATE ${PROJECT_SOURCE_DIR})
gtest_discover_tests(test_points DISCOVERY_TIMEOUT 60)
