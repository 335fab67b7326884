# The tile's selection: level of detail by screen-space error, exact frustum
# culling, normal cones, the PLP front and its budget, the cPLP batch
# interface (with a CPU stand-in for the GL test), residency fallback, seams,
# and the camera predictors; all on hierarchies built in memory.
add_executable(test_selection
  lod_test.cpp
  frustum_cull_test.cpp
  normal_cone_test.cpp
  selector_test.cpp
  conservative_test.cpp
  camera_predictor_test.cpp
  test_hierarchy.cpp
)
target_link_libraries(test_selection PRIVATE tessera_selection GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_selection DISCOVERY_TIMEOUT 60)

# On a real dataset made by the builder library (which brings in the GL
# renderer for the visibility coefficients, so it is its own executable).
add_executable(test_selection_dataset real_dataset_test.cpp)
target_link_libraries(test_selection_dataset PRIVATE tessera_selection tessera_builder GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_selection_dataset DISCOVERY_TIMEOUT 60)
