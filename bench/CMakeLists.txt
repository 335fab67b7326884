# Benchmarks print figures; they are never timed assertions.
add_executable(tessera-bench-barrier barrier_bench.cpp)
target_link_libraries(tessera-bench-barrier PRIVATE tessera_server tessera_warnings)
add_executable(tessera-bench-dataset-codec dataset_codec_bench.cpp)
target_link_libraries(tessera-bench-dataset-codec PRIVATE tessera_dataset tessera_input tessera_warnings)
# The levels' stored errors against their sampled deviation from the finest geometry.
add_executable(tessera-bench-level-error level_error_bench.cpp)
target_link_libraries(tessera-bench-level-error PRIVATE tessera_dataset tessera_warnings)
add_executable(tessera-bench-visibility-test visibility_test_bench.cpp)
target_link_libraries(tessera-bench-visibility-test PRIVATE tessera_render CLI11::CLI11 tessera_warnings)
add_executable(tessera-bench-coefficients coefficients_bench.cpp)
target_link_libraries(tessera-bench-coefficients PRIVATE tessera_builder CLI11::CLI11 tessera_warnings)
if(TESSERA_BUILD_TESTS)
  # The inputs' throughput, on the generated files of the input tests.
  find_package(GTest REQUIRED)
  add_executable(tessera-bench-input input_throughput_bench.cpp)
  target_link_libraries(tessera-bench-input PRIVATE tessera_input GTest::gtest_main tessera_warnings)
endif()
add_executable(tessera-bench-raytrace raytrace_bench.cpp)
target_link_libraries(tessera-bench-raytrace PRIVATE
  tessera_raytrace tessera_render tessera_selection tessera_builder tessera_input CLI11::CLI11 tessera_warnings)
# A projector's final pass (blend, warp) a frame, on the CPU.
add_executable(tessera-bench-final-pass final_pass_bench.cpp)
target_link_libraries(tessera-bench-final-pass PRIVATE tessera_projector CLI11::CLI11 tessera_warnings)
target_include_directories(tessera-bench-final-pass PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(tessera-bench-final-pass PRIVATE TESSERA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The point renderer's cost a splat, by splat mode and projected size.
add_executable(tessera-bench-point-draw point_draw_bench.cpp)
target_link_libraries(tessera-bench-point-draw PRIVATE tessera_render CLI11::CLI11 tessera_warnings)
