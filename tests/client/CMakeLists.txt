# Unit tests of tessera-client's pieces: mosaic layout, stats aggregation,
# path playback frames, camera control, options, and the tile hub over real
# loopback sockets (a fake tile written with POSIX sockets).
add_executable(tessera_client_tests
  camera_controller_test.cpp
  client_options_test.cpp
  mosaic_test.cpp
  path_frames_test.cpp
  stats_test.cpp
  tile_hub_test.cpp
  wall_monitor_test.cpp
)
target_link_libraries(tessera_client_tests PRIVATE
  tessera_client_lib GTest::gtest_main tessera_warnings)
gtest_discover_tests(tessera_client_tests DISCOVERY_TIMEOUT 30)
