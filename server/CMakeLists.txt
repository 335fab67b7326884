# The tile server: one MPI rank per tile. tessera_server holds the camera link
# to the client, the frame agreement between ranks, the tile scenes (a mesh
# in memory, rasterized or ray-traced; a dataset out of core) and the frame
# loop; tessera-server is its command line.
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(Boost 1.74 REQUIRED COMPONENTS system)
add_library(tessera_server STATIC
  client_link.cpp
  frame_sync.cpp
  frame_rate_target.cpp
  dataset_tile.cpp
  dataset_choices.cpp
  gpu_residency.cpp
  look_ahead.cpp
  tile_scene.cpp
  mesh_tile_scene.cpp
  traced_mesh_scene.cpp
  dataset_tile_scene.cpp
  traced_dataset_scene.cpp
  point_dataset_scene.cpp
  cache_waits.cpp
  wall_capture.cpp
  tile_server.cpp
)
target_link_libraries(tessera_server
  PUBLIC tessera_ooc tessera_selection tessera_render tessera_input tessera_auth tessera_common MPI::MPI_CXX
    Threads::Threads
  PRIVATE Boost::system tessera_image_io tessera_projector tessera_raytrace tessera_warnings)

# The command line around runTileServer().
add_executable(tessera-server server_main.cpp)
target_link_libraries(tessera-server PRIVATE tessera_server tessera_input CLI11::CLI11 tessera_warnings)
