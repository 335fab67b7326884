# The ray-traced tile renderer's tests: its pool, its lighting against the
# shader's formula, and its images against SceneRenderer's of the same mesh,
# camera and frustum (headless GL through EGL; those skip where no OpenGL 4.5
# core context can be made). Set TESSERA_TEST_DUMP=1 to write both images of
# every comparison into the working directory.
add_executable(test_raytrace mesh_tracer_test.cpp headlight_test.cpp thread_pool_test.cpp)
target_link_libraries(test_raytrace PRIVATE
  tessera_raytrace tessera_render tessera_input tessera_image_io tessera_common GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_raytrace PROPERTIES LABELS "raytrace" DISCOVERY_TIMEOUT 60)

# The ray tracer of a dataset out of core against NodeRenderer, on datasets
# the real builder makes of the plant in a temporary directory; its level
# scenes' bytes, and their builds on several threads, without GL.
add_executable(test_raytrace_nodes node_tracer_test.cpp)
target_link_libraries(test_raytrace_nodes PRIVATE
  tessera_raytrace tessera_render tessera_selection tessera_builder tessera_input tessera_image_io tessera_common
  GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_raytrace_nodes PROPERTIES LABELS "raytrace" DISCOVERY_TIMEOUT 60)

# The pool alone, for scripts/tsan.sh: Embree and TBB are not built with
# ThreadSanitizer, so the tracer's own tests stay out of it. Its tests also
# run in test_raytrace above; this program is not registered twice.
add_executable(test_raytrace_pool thread_pool_test.cpp)
target_link_libraries(test_raytrace_pool PRIVATE tessera_raytrace GTest::gtest_main tessera_warnings)
