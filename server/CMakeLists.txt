add_subdirectory(render)
add_subdirectory(ooc)
add_subdirectory(selection)

# The tile server: one MPI rank per tile.
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(Boost 1.74 REQUIRED COMPONENTS system)
add_executable(tessera-server
  server_main.cpp
  client_link.cpp
  frame_sync.cpp
  dataset_tile.cpp
)
target_link_libraries(tessera-server PRIVATE
  tessera_ooc tessera_selection tessera_render tessera_input tessera_image_io tessera_common
  MPI::MPI_CXX Boost::system CLI11::CLI11 Threads::Threads tessera_warnings)
