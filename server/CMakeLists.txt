add_subdirectory(render)

# The tile server: one MPI rank per tile.
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(Boost 1.74 REQUIRED COMPONENTS system)
add_executable(tessera-server
  server_main.cpp
  client_link.cpp
  frame_sync.cpp
)
target_link_libraries(tessera-server PRIVATE
  tessera_render tessera_input tessera_image_io tessera_common
  MPI::MPI_CXX Boost::system CLI11::CLI11 Threads::Threads tessera_warnings)
# Launch with this, never a bare `mpirun` (it may belong to another MPI).
set(TESSERA_MPIEXEC ${MPIEXEC_EXECUTABLE} CACHE INTERNAL "mpiexec matching the MPI we built with")
