# Unit tests of tessera-client's pieces: mosaic layout, stats aggregation,
# path playback frames, camera control, options, and the tile hub over real
# loopback sockets (a fake tile written with POSIX sockets).
add_executable(test_client
  camera_controller_test.cpp
  client_options_test.cpp
  mosaic_test.cpp
  path_frames_test.cpp
  path_recorder_test.cpp
  start_view_test.cpp
  stats_test.cpp
  tile_hub_test.cpp
  wall_monitor_test.cpp
  write_queue_test.cpp
)
target_link_libraries(test_client PRIVATE
  tessera_client_lib GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_client DISCOVERY_TIMEOUT 30)

# The window layer, in its own executable so that it can also run under
# xvfb-run (when installed); without DISPLAY the drawing test skips.
add_executable(test_client_window window_test.cpp)
target_link_libraries(test_client_window PRIVATE
  tessera_client_lib GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_client_window PROPERTIES LABELS "window" DISCOVERY_TIMEOUT 30)
if(TESSERA_WITH_GLFW)
  find_program(TESSERA_XVFB_RUN xvfb-run)
  if(TESSERA_XVFB_RUN)
    add_test(NAME test_client_window_under_xvfb
             COMMAND ${TESSERA_XVFB_RUN} -a -s "-screen 0 1024x768x24 -noreset"
                     $<TARGET_FILE:test_client_window>)
    # A test that skips inside the binary leaves exit status 0: report it as
    # skipped, not passed.
    set_tests_properties(test_client_window_under_xvfb PROPERTIES LABELS "window"
                         SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  endif()
endif()
