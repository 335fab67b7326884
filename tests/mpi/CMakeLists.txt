# MPI tests have their own main and are registered with the ranks they need.
find_package(MPI REQUIRED COMPONENTS CXX)
add_executable(test_frame_sync frame_sync_test.cpp ${PROJECT_SOURCE_DIR}/server/frame_sync.cpp)
target_include_directories(test_frame_sync PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(test_frame_sync PRIVATE MPI::MPI_CXX tessera_warnings)
tessera_add_mpi_test(NAME frame_sync_4_ranks RANKS 4
  COMMAND ${TESSERA_MPIEXEC} -n 4 $<TARGET_FILE:test_frame_sync>)
