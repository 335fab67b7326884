# The render library's own tests: the chunker, the GL renderers and their
# platforms, headless through EGL.
# The chunker: no GL, and no OpenImageIO (whose 250 shared libraries take
# about a second to load in every test process).
add_executable(test_render_chunker chunker_test.cpp)
target_link_libraries(test_render_chunker PRIVATE tessera_render GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_render_chunker PROPERTIES LABELS "render" DISCOVERY_TIMEOUT 60)

# Headless rendering through EGL surfaceless (llvmpipe here); each test skips
# when no OpenGL 4.5 core context can be made. Set TESSERA_TEST_DUMP=1 to
# write the stitching images into the working directory. The builder is
# linked for the one test that draws a mesh file through a dataset. Beside
# them: the framebuffer that shows a CPU image, and the back-face rule of
# whole-tile probes (no GL).
add_executable(test_render_scene scene_renderer_test.cpp image_framebuffer_test.cpp back_faces_test.cpp)
target_link_libraries(test_render_scene PRIVATE
  tessera_render tessera_builder tessera_image_io tessera_common GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_render_scene PROPERTIES LABELS "render" DISCOVERY_TIMEOUT 60)

if(TESSERA_WITH_GLFW)
  # The window platform. Without DISPLAY the drawing test skips; under
  # xvfb-run (when installed) it runs for real. -noreset: the binary opens a
  # display again after closing one, and a resetting server refuses it.
  add_executable(test_render_window window_platform_test.cpp)
  target_link_libraries(test_render_window PRIVATE tessera_render GTest::gtest_main tessera_warnings)
  gtest_discover_tests(test_render_window PROPERTIES LABELS "render;window" DISCOVERY_TIMEOUT 60)
  find_program(TESSERA_XVFB_RUN xvfb-run)
  if(TESSERA_XVFB_RUN)
    add_test(NAME test_render_window_under_xvfb
             COMMAND ${TESSERA_XVFB_RUN} -a -s "-screen 0 1024x768x24 -noreset" $<TARGET_FILE:test_render_window>)
    # The binary runs whole, so a test in it that skips (GTEST_SKIP) would
    # leave exit status 0: report it as skipped, not passed.
    set_tests_properties(test_render_window_under_xvfb PROPERTIES LABELS "render;window"
                         SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  endif()
endif()

# The out-of-core renderer and the box visibility tests, headless like the
# above; the dataset comes from the real builder in a temporary directory.
add_executable(test_render_nodes node_renderer_test.cpp box_visibility_test.cpp range_allocator_test.cpp
  point_renderer_test.cpp)
target_link_libraries(test_render_nodes PRIVATE
  tessera_render tessera_builder tessera_image_io tessera_common GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_render_nodes PROPERTIES LABELS "render" DISCOVERY_TIMEOUT 60)

# Extreme numbers and frusta: a path 1e7 m away, near 1e-3 and far 1e7 in one
# view, fields of view of 1 and 170 degrees, a 16x1 wall, a camera on a node's
# face and inside the model (issue 6), each against a reference image or an
# exact count.
add_executable(test_render_extreme extreme_cases_test.cpp)
target_link_libraries(test_render_extreme PRIVATE
  tessera_render tessera_selection tessera_builder tessera_image_io tessera_common GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_render_extreme PROPERTIES LABELS "render" DISCOVERY_TIMEOUT 60)

