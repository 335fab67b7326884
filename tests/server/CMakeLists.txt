# The chunker: no GL, and no OpenImageIO (whose 250 shared libraries take
# about a second to load in every test process).
add_executable(server_chunker_tests chunker_test.cpp)
target_link_libraries(server_chunker_tests PRIVATE tessera_render GTest::gtest_main tessera_warnings)
gtest_discover_tests(server_chunker_tests PROPERTIES LABELS "render" DISCOVERY_TIMEOUT 60)

# Headless rendering through EGL surfaceless (llvmpipe here); each test skips
# when no OpenGL 4.5 core context can be made. Set TESSERA_TEST_DUMP=1 to
# write the stitching images into the working directory. The builder is
# linked for the one test that draws a mesh file through a dataset.
add_executable(server_render_tests scene_renderer_test.cpp)
target_link_libraries(server_render_tests PRIVATE
  tessera_render tessera_builder tessera_image_io tessera_common GTest::gtest_main tessera_warnings)
gtest_discover_tests(server_render_tests PROPERTIES LABELS "render" DISCOVERY_TIMEOUT 60)

if(TESSERA_WITH_GLFW)
  # The window platform. Without DISPLAY the drawing test skips; under
  # xvfb-run (when installed) it runs for real.
  add_executable(server_window_tests window_platform_test.cpp)
  target_link_libraries(server_window_tests PRIVATE tessera_render GTest::gtest_main tessera_warnings)
  gtest_discover_tests(server_window_tests PROPERTIES LABELS "render;window" DISCOVERY_TIMEOUT 60)
  find_program(TESSERA_XVFB_RUN xvfb-run)
  if(TESSERA_XVFB_RUN)
    add_test(NAME server_window_tests_under_xvfb
             COMMAND ${TESSERA_XVFB_RUN} -a -s "-screen 0 1024x768x24" $<TARGET_FILE:server_window_tests>)
    # The binary runs whole, so a test in it that skips (GTEST_SKIP) would
    # leave exit status 0: report it as skipped, not passed.
    set_tests_properties(server_window_tests_under_xvfb PROPERTIES LABELS "render;window"
                         SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  endif()
endif()

# The reference renderer binary: a small plant on the small wall, and the
# errors it must give for bad input. Each runs under expect_output.sh, which
# checks the exit status as well as the output (PASS_REGULAR_EXPRESSION alone
# would pass a command that printed the line and then failed).
set(expect_output ${CMAKE_CURRENT_SOURCE_DIR}/expect_output.sh)
set(render_out ${CMAKE_CURRENT_BINARY_DIR}/render_out)
file(MAKE_DIRECTORY ${render_out})
add_test(NAME tessera_render_whole_wall
         COMMAND ${expect_output} --fresh ${render_out}/whole.png 0 "whole wall [0-9]+x[0-9]+.*triangles drawn"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json --triangles 20000
                 --path ${PROJECT_SOURCE_DIR}/config/paths/plant_orbit.path --frame 3 --rate 30
                 --output ${render_out}/whole.png)
add_test(NAME tessera_render_one_tile
         COMMAND ${expect_output} --fresh ${render_out}/tile1.png 0 "tile 1 [0-9]+x[0-9]+"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json --triangles 20000
                 --eye=-80,-60,25 --target=0,0,5 --tile 1 --output ${render_out}/tile1.png)
add_test(NAME tessera_render_rejects_missing_tile
         COMMAND ${expect_output} 1 "--tile 9 does not exist.*valid 0..3"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json --triangles 100
                 --eye 1,1,1 --target 0,0,0 --tile 9 --output ${render_out}/never.png)
add_test(NAME tessera_render_rejects_missing_wall_file
         COMMAND ${expect_output} 1 "no-such-wall.json: cannot open"
                 $<TARGET_FILE:tessera-render> --wall ${render_out}/no-such-wall.json --eye 1,1,1 --target 0,0,0
                 --output ${render_out}/never.png)
add_test(NAME tessera_render_rejects_bad_vector
         COMMAND ${expect_output} 1 "three comma-separated numbers"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json --eye 1,1
                 --target 0,0,0 --output ${render_out}/never.png)
set_tests_properties(tessera_render_whole_wall tessera_render_one_tile tessera_render_rejects_missing_tile
                     tessera_render_rejects_missing_wall_file tessera_render_rejects_bad_vector
                     PROPERTIES LABELS "render")

# The out-of-core renderer and the box visibility tests, headless like the
# above; the dataset comes from the real builder in a temporary directory.
add_executable(server_node_render_tests node_renderer_test.cpp box_visibility_test.cpp range_allocator_test.cpp)
target_link_libraries(server_node_render_tests PRIVATE
  tessera_render tessera_builder tessera_image_io tessera_common GTest::gtest_main tessera_warnings)
gtest_discover_tests(server_node_render_tests PROPERTIES LABELS "render" DISCOVERY_TIMEOUT 60)

# Extreme numbers and frusta: a path 1e7 m away, near 1e-3 and far 1e7 in one
# view, fields of view of 1 and 170 degrees, a 16x1 wall, a camera on a node's
# face and inside the model (issue 6), each against a reference image or an
# exact count.
add_executable(server_extreme_tests extreme_cases_test.cpp)
target_link_libraries(server_extreme_tests PRIVATE
  tessera_render tessera_selection tessera_builder tessera_image_io tessera_common GTest::gtest_main tessera_warnings)
gtest_discover_tests(server_extreme_tests PROPERTIES LABELS "render" DISCOVERY_TIMEOUT 60)

# tessera-render --dataset: the out-of-core "draw everything" reference (in
# two arena passes) against the in-memory renderer for one tile of the same
# 60k-triangle plant. Tolerance (idiff): at most 0.2% of pixels off by more
# than 32/255 and 0.5% by more than 2/255 (16-bit positions and 8-bit
# normals in the dataset); measured here: 0.016% and 0.023%. idiff exits 0
# within both (PASS), 1 over the second (WARNING), 2 over the first
# (FAILURE), more for a missing file or a size mismatch; CTest fails every
# status but 0. Both renders check their exit status and remove their image
# before they draw, so the comparison never reads a stale one. The
# tolerance fails the same dataset tile against the mesh drawn 1/30 s later
# along the path (frame 4: 23% of pixels over 32/255) and the dataset tile
# with one of its 40 leaves in view left out (2.2%).
find_program(TESSERA_IDIFF idiff REQUIRED)  # openimageio-tools, scripts/setup.sh
set(dataset_out ${CMAKE_CURRENT_BINARY_DIR}/dataset_out)
add_test(NAME tessera_render_dataset_setup
         COMMAND tessera-build plant:60000 -o ${dataset_out}/plant.tess --max-triangles-per-leaf 2000 --overwrite)
set_tests_properties(tessera_render_dataset_setup PROPERTIES FIXTURES_SETUP render_dataset LABELS "render")
add_test(NAME tessera_render_dataset_tile
         COMMAND ${expect_output} --fresh ${dataset_out}/tile2_dataset.png 0
                 "tile 2 [0-9]+x[0-9]+.*leaves at level 0, [2-9] passes"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json
                 --dataset ${dataset_out}/plant.tess --arena-mib 1 --tile 2
                 --path ${PROJECT_SOURCE_DIR}/config/paths/plant_orbit.path --frame 3 --rate 30
                 --output ${dataset_out}/tile2_dataset.png)
set_tests_properties(tessera_render_dataset_tile PROPERTIES FIXTURES_REQUIRED render_dataset
                     FIXTURES_SETUP render_dataset_images LABELS "render")
add_test(NAME tessera_render_dataset_mesh_tile
         COMMAND ${expect_output} --fresh ${dataset_out}/tile2_mesh.png 0 "tile 2 [0-9]+x[0-9]+.*60000 triangles drawn"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json
                 --triangles 60000 --tile 2 --path ${PROJECT_SOURCE_DIR}/config/paths/plant_orbit.path --frame 3
                 --rate 30 --output ${dataset_out}/tile2_mesh.png)
set_tests_properties(tessera_render_dataset_mesh_tile PROPERTIES FIXTURES_SETUP render_dataset_images LABELS "render")
add_test(NAME tessera_render_dataset_matches_mesh
         COMMAND ${TESSERA_IDIFF} -fail 0.126 -failpercent 0.2 -warn 0.0079 -warnpercent 0.5
                 ${dataset_out}/tile2_dataset.png ${dataset_out}/tile2_mesh.png)
set_tests_properties(tessera_render_dataset_matches_mesh PROPERTIES FIXTURES_REQUIRED render_dataset_images
                     LABELS "render")

# The server's camera link against the client's tile hub over loopback
# sockets (both real, each on its own Asio thread); scripts/tsan.sh runs it
# under ThreadSanitizer.
find_package(Boost 1.74 REQUIRED COMPONENTS system)
add_executable(server_link_tests client_link_test.cpp ${PROJECT_SOURCE_DIR}/server/client_link.cpp)
target_include_directories(server_link_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(server_link_tests PRIVATE
  tessera_client_lib tessera_common Boost::system Threads::Threads GTest::gtest_main tessera_warnings)
gtest_discover_tests(server_link_tests PROPERTIES LABELS "net" DISCOVERY_TIMEOUT 60)
