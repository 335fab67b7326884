# The server library: its camera link, its frame agreement and its table of
# tile-scene kinds.
# The server's camera link against the client's tile hub over loopback
# sockets (both real, each on its own Asio thread); scripts/tsan.sh runs it
# under ThreadSanitizer.
add_executable(test_server_link client_link_test.cpp)
target_link_libraries(test_server_link PRIVATE
  tessera_server tessera_client_lib GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_server_link PROPERTIES LABELS "net" DISCOVERY_TIMEOUT 60)

# Which kind of tile scene draws for which scene options (no GL, no MPI).
add_executable(test_server_tile_scene tile_scene_test.cpp)
target_link_libraries(test_server_tile_scene PRIVATE tessera_server GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_server_tile_scene DISCOVERY_TIMEOUT 60)

# MPI tests have their own main and are registered with the ranks they need.
add_executable(test_server_frame_sync frame_sync_test.cpp)
target_link_libraries(test_server_frame_sync PRIVATE tessera_server tessera_warnings)
tessera_add_mpi_test(NAME frame_sync_4_ranks RANKS 4
  COMMAND ${TESSERA_MPIEXEC} -n 4 $<TARGET_FILE:test_server_frame_sync>)

# Frames drawn while the camera rests, through a ray-traced dataset tile (no
# GL, no MPI; the dataset from the real builder).
add_executable(test_server_rest_frame rest_frame_test.cpp)
target_link_libraries(test_server_rest_frame PRIVATE tessera_server tessera_builder tessera_input GTest::gtest_main
                      tessera_warnings)
gtest_discover_tests(test_server_rest_frame PROPERTIES LABELS "raytrace" DISCOVERY_TIMEOUT 60)

# The frame-rate target's threshold against model walls.
add_executable(test_server_frame_rate_target frame_rate_target_test.cpp)
target_link_libraries(test_server_frame_rate_target PRIVATE tessera_server GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_server_frame_rate_target DISCOVERY_TIMEOUT 60)

# The point budget of a point dataset's tile, through its TileScene (headless
# GL, no MPI; the dataset from the real point builder).
add_executable(test_server_point_budget point_budget_test.cpp)
target_link_libraries(test_server_point_budget PRIVATE tessera_server tessera_points tessera_input tessera_image_io
                      GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_server_point_budget PROPERTIES LABELS "render" DISCOVERY_TIMEOUT 60)
