# The geometry cache and its fetch threads, on real datasets written into
# temporary directories. scripts/tsan.sh builds and runs these under
# ThreadSanitizer.
find_package(meshoptimizer REQUIRED)
add_executable(test_ooc
  ${PROJECT_SOURCE_DIR}/tests/dataset/dataset_test_util.cpp
  ooc_test_util.cpp
  geometry_cache_test.cpp
  geometry_fetcher_test.cpp
  cache_storm_test.cpp
)
target_link_libraries(test_ooc PRIVATE
  tessera_ooc tessera_dataset meshoptimizer::meshoptimizer GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_ooc PROPERTIES LABELS "ooc" DISCOVERY_TIMEOUT 60)
