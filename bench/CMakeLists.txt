# Benchmarks print figures; they are never timed assertions.
find_package(MPI REQUIRED COMPONENTS CXX)
add_executable(tessera-bench-barrier barrier_bench.cpp ${PROJECT_SOURCE_DIR}/server/frame_sync.cpp)
target_include_directories(tessera-bench-barrier PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(tessera-bench-barrier PRIVATE MPI::MPI_CXX tessera_warnings)
add_executable(tessera-bench-dataset-codec dataset_codec_bench.cpp)
target_link_libraries(tessera-bench-dataset-codec PRIVATE tessera_dataset tessera_input tessera_warnings)
add_executable(tessera-bench-visibility-test visibility_test_bench.cpp)
target_link_libraries(tessera-bench-visibility-test PRIVATE tessera_render CLI11::CLI11 tessera_warnings)
