# Integration tests: the real binaries, mpiexec ranks, sockets on loopback,
# files on disk. Each script is one test; it prints what it checks.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(env
  TESSERA_BUILD_DIR=${PROJECT_BINARY_DIR}
  TESSERA_SOURCE_DIR=${PROJECT_SOURCE_DIR}
  TESSERA_MPIEXEC=${TESSERA_MPIEXEC}
  PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}
  PYTHONUNBUFFERED=1)

function(tessera_integration_test name ranks script)
  tessera_add_mpi_test(NAME ${name} RANKS ${ranks}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/${script} ${ARGN})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${env}" TIMEOUT 900 SKIP_RETURN_CODE 77)
endfunction()

tessera_integration_test(wall_refusals 4 test_refusals.py)
tessera_integration_test(wall_one_frame_one_camera 4 test_one_frame_one_camera.py)
tessera_integration_test(wall_stitching 4 test_stitching.py)
# The same two invariants with the tiles ray-traced (tessera-server --renderer
# embree); and wall_windows below.
tessera_integration_test(wall_one_frame_one_camera_embree 4 test_one_frame_one_camera.py embree)
tessera_integration_test(wall_stitching_embree 4 test_stitching.py embree)
tessera_integration_test(wall_recovery 4 test_recovery.py)
# The window tests read back what the X screen shows with test_screen_dump.
if(TESSERA_WITH_GLFW)
  find_package(X11 REQUIRED)
  add_executable(test_screen_dump screen_dump.cpp)
  target_link_libraries(test_screen_dump PRIVATE X11::X11 tessera_warnings)
endif()
# The projector wall's test sums what the projectors show in light.
add_executable(test_light_sum light_sum.cpp)
target_link_libraries(test_light_sum PRIVATE tessera_image_io tessera_warnings)
target_include_directories(test_light_sum PRIVATE ${PROJECT_SOURCE_DIR})
tessera_integration_test(wall_projectors 2 test_projectors.py)
tessera_integration_test(wall_tracked 4 test_tracked.py)
tessera_integration_test(wall_secret 2 test_secret.py)
tessera_integration_test(wall_windows 2 test_windows.py)
tessera_integration_test(wall_windows_projectors 2 test_windows.py gl projectors)
tessera_integration_test(wall_windows_embree 2 test_windows.py embree)
tessera_integration_test(wall_interactive 4 test_interactive.py)
tessera_integration_test(wall_slow_client 4 test_slow_client.py)
tessera_integration_test(wall_main_command 4 test_main_command.py)
tessera_integration_test(wall_camera_fit 4 test_camera_fit.py generated)
tessera_integration_test(wall_camera_fit_bunny 4 test_camera_fit.py bunny)
tessera_integration_test(ooc_conservative 4 test_ooc_conservative.py)
tessera_integration_test(ooc_approximate 4 test_ooc_approximate.py)
tessera_integration_test(ooc_lod 4 test_ooc_lod.py)
# The same wall out of core with the tiles ray-traced: the levels each tile
# chose against tessera-render --renderer embree's whole-wall reference.
tessera_integration_test(ooc_lod_embree 4 test_ooc_lod.py embree)
# Point datasets on the wall: stitching with levels of detail, one camera a
# frame, additive and opaque splats.
tessera_integration_test(points_wall 4 test_points_wall.py)
tessera_integration_test(ooc_memory 4 test_ooc_memory.py)
tessera_integration_test(ooc_memory_embree 4 test_ooc_memory.py embree)
tessera_integration_test(ooc_corrupt 4 test_ooc_corrupt.py)
tessera_integration_test(ooc_corrupt_embree 4 test_ooc_corrupt.py embree)
tessera_integration_test(ooc_revisit 4 test_ooc_revisit.py)
tessera_integration_test(ooc_cones 4 test_ooc_cones.py)
tessera_integration_test(ooc_late 4 test_ooc_late.py)
tessera_integration_test(ooc_refine 4 test_ooc_refine.py)
tessera_integration_test(ooc_refine_embree 4 test_ooc_refine.py embree)
# No MPI: tessera-render --mesh against --dataset for meshes written at test
# time (normal_meshes.py) and the bunny of ../shared when present.
tessera_integration_test(ooc_mesh_normals 2 test_mesh_normals.py)
# Faults: a server rank that dies or hangs, a cut link, a stalled tile, a disk
# that fills up or is read-only during a build.
function(tessera_fault_test name ranks script)
  tessera_integration_test(${name} ${ranks} ${script})
  set_property(TEST ${name} APPEND PROPERTY LABELS faults)
endfunction()
tessera_fault_test(faults_server_death 4 test_faults_server_death.py)
tessera_fault_test(faults_stall 4 test_faults_stall.py)
tessera_fault_test(faults_disk 1 test_faults_disk.py)

# scripts/load_test.sh --short: 8 ranks, 1 kHz cameras, here for 40 s (the
# memory's growth is measured over the last 20); memory flat and every
# frame's camera within the barrier's bound. Label load (exclude with -LE load).
# Nine processes on CI's two cores: a camera can wait for a CPU longer than
# the script's default 100 ms allowance (a clean CI run saw 127 ms in one
# frame of 1919), so this test allows 250 ms; the bound itself is unchanged.
tessera_add_mpi_test(NAME load_short RANKS 8
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/load_test.sh --short --seconds 40 --no-build --slack-ms 250
          --out ${PROJECT_BINARY_DIR}/test-output/load_short)
set_tests_properties(load_short PROPERTIES ENVIRONMENT "${env}" TIMEOUT 600 RUN_SERIAL TRUE)
set_property(TEST load_short APPEND PROPERTY LABELS "faults;load")

# The benchmarks' small modes (scripts/bench_ooc.sh, scripts/bench_quality.sh,
# scripts/bench_scaling.sh): every run completes, the CSV, table and plot
# exist, parse and name the scene, and the figures clear the small mode's
# floors (image accuracy, coverage, triangle budgets, prefetch bytes,
# duplication, predicted speed-up; each floor's measurement is stated in
# bench/*_bench.py). No wall-clock time is checked. The scaling one starts up
# to 8 ranks.
foreach(bench ooc quality scaling)
  if(bench STREQUAL "scaling")
    set(ranks 8)
  else()
    set(ranks 4)
  endif()
  tessera_add_mpi_test(NAME bench_${bench}_small RANKS ${ranks}
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/bench_${bench}.sh --small --no-build --check
            --out ${PROJECT_BINARY_DIR}/test-output/bench_${bench}_small
            --datasets ${PROJECT_BINARY_DIR}/test-output/datasets)
  set_tests_properties(bench_${bench}_small PROPERTIES ENVIRONMENT "${env}" TIMEOUT 900 RUN_SERIAL TRUE)
endforeach()

# bench_quality.sh --small on a mesh of ../shared (skipped when absent): the
# draw-everything baseline draws that mesh in memory and its row names it;
# the dataset cache reuses, and rebuilds what a cut-short build left.
tessera_integration_test(bench_quality_mesh 4 test_bench_mesh.py)
set_tests_properties(bench_quality_mesh PROPERTIES RUN_SERIAL TRUE
  ENVIRONMENT "${env};TESSERA_MODELS_DIR=${PROJECT_SOURCE_DIR}/../shared/data/models")

# bench_quality.sh --small on a generated point cloud: the baseline draws
# every point at the finest level, the point budget holds on every tile.
tessera_integration_test(bench_quality_points 4 test_bench_points.py)
set_tests_properties(bench_quality_points PROPERTIES RUN_SERIAL TRUE ENVIRONMENT "${env}")
