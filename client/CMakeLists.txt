# tessera-client: cameras out to the tile servers, frame stats and thumbnails
# back; headless camera-path playback or an interactive mosaic window.
# Everything but main() is in tessera_client_lib so that tests link the pieces.
find_package(Boost 1.74 REQUIRED COMPONENTS system)

# The window layer: GLFW, or a stub that says the build has none.
if(TESSERA_WITH_GLFW)
  find_package(glfw3 3.3 REQUIRED)
  find_package(OpenGL REQUIRED)
  set(tessera_client_window window_glfw.cpp)
else()
  set(tessera_client_window window_absent.cpp)
endif()

add_library(tessera_client_lib STATIC
  camera_controller.cpp
  client_app.cpp
  client_log.cpp
  client_options.cpp
  head_source.cpp
  interactive.cpp
  mosaic.cpp
  path_frames.cpp
  path_recorder.cpp
  player.cpp
  run_summary.cpp
  start_view.cpp
  stats.cpp
  stats_csv.cpp
  stop_signal.cpp
  tile_hub.cpp
  wall_monitor.cpp
  write_queue.cpp
  ${tessera_client_window}
)
target_include_directories(tessera_client_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tessera_client_lib
  PUBLIC tessera_image_io tessera_auth tessera_common nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE Boost::system CLI11::CLI11 tessera_warnings)
if(TESSERA_WITH_GLFW)
  target_link_libraries(tessera_client_lib PRIVATE glfw OpenGL::GL)
endif()

add_executable(tessera-client client_main.cpp)
target_link_libraries(tessera-client PRIVATE tessera_client_lib tessera_warnings)
