# The out-of-core builder: every triangle arrives, boxes hold their geometry,
# errors are monotonic, builds are deterministic, coincident clusters stop,
# failures leave nothing behind, peak memory of a real build is bounded, and a
# dataset grown by `add` in sections equals one built at once.
add_executable(test_builder builder_test.cpp visibility_test.cpp append_test.cpp vertex_clustering_test.cpp
  degenerate_test.cpp spill_file_test.cpp fine_cells_test.cpp build_tool_test.cpp level_error_test.cpp
  lod_chain_test.cpp)
target_link_libraries(test_builder PRIVATE tessera_builder tessera_render tessera_image_io GTest::gtest_main tessera_warnings)
# The real models live beside the checkout; the tests using them skip when they are absent.
target_compile_definitions(test_builder PRIVATE TESSERA_BUILD_TOOL="$<TARGET_FILE:tessera-build>"
  TESSERA_MODELS_DIR="${PROJECT_SOURCE_DIR}/../shared/data/models")
add_dependencies(test_builder tessera-build)
gtest_discover_tests(test_builder DISCOVERY_TIMEOUT 60)
