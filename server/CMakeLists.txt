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
# Launch with this, never a bare `mpirun`: /usr/bin/mpiexec is an alternatives
# link that flips to OpenMPI's when that is installed too (ParaView pulls it
# in), and a build against MPICH then starts N singletons. Prefer MPICH's own
# name when MPICH is what we link.
set(mpiexec ${MPIEXEC_EXECUTABLE})
if(MPI_CXX_LIBRARY_VERSION_STRING MATCHES "MPICH" OR MPI_CXX_LIBRARIES MATCHES "mpich")
  find_program(TESSERA_MPIEXEC_MPICH NAMES mpiexec.mpich mpiexec.hydra)
  if(TESSERA_MPIEXEC_MPICH)
    set(mpiexec ${TESSERA_MPIEXEC_MPICH})
  endif()
endif()
set(TESSERA_MPIEXEC ${mpiexec} CACHE INTERNAL "mpiexec matching the MPI we built with")
