# The programs of tools/ as a user runs them.
# The reference renderer binary: a small plant on the small wall, and the
# errors it must give for bad input. Each runs under expect_output.sh, which
# checks the exit status as well as the output (PASS_REGULAR_EXPRESSION alone
# would pass a command that printed the line and then failed).
set(expect_output ${CMAKE_CURRENT_SOURCE_DIR}/expect_output.sh)
set(render_out ${CMAKE_CURRENT_BINARY_DIR}/render_out)
file(MAKE_DIRECTORY ${render_out})
add_test(NAME tessera_render_whole_wall
         COMMAND ${expect_output} --fresh ${render_out}/whole.png 0 "whole wall [0-9]+x[0-9]+.*triangles drawn"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json --triangles 20000
                 --path ${PROJECT_SOURCE_DIR}/config/paths/plant_orbit.path --frame 3 --rate 30
                 --output ${render_out}/whole.png)
add_test(NAME tessera_render_one_tile
         COMMAND ${expect_output} --fresh ${render_out}/tile1.png 0 "tile 1 [0-9]+x[0-9]+"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json --triangles 20000
                 --eye=-80,-60,25 --target=0,0,5 --tile 1 --output ${render_out}/tile1.png)
add_test(NAME tessera_render_rejects_missing_tile
         COMMAND ${expect_output} 1 "--tile 9 does not exist.*valid 0..3"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json --triangles 100
                 --eye 1,1,1 --target 0,0,0 --tile 9 --output ${render_out}/never.png)
add_test(NAME tessera_render_rejects_missing_wall_file
         COMMAND ${expect_output} 1 "no-such-wall.json: cannot open"
                 $<TARGET_FILE:tessera-render> --wall ${render_out}/no-such-wall.json --eye 1,1,1 --target 0,0,0
                 --output ${render_out}/never.png)
add_test(NAME tessera_render_rejects_bad_vector
         COMMAND ${expect_output} 1 "three comma-separated numbers"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json --eye 1,1
                 --target 0,0,0 --output ${render_out}/never.png)
set_tests_properties(tessera_render_whole_wall tessera_render_one_tile tessera_render_rejects_missing_tile
                     tessera_render_rejects_missing_wall_file tessera_render_rejects_bad_vector
                     PROPERTIES LABELS "render")

# tessera-render --dataset: the out-of-core "draw everything" reference (in
# two arena passes) against the in-memory renderer for one tile of the same
# 60k-triangle plant. Tolerance (idiff): at most 0.2% of pixels off by more
# than 32/255 and 0.5% by more than 2/255 (16-bit positions and 8-bit
# normals in the dataset); measured here: 0.016% and 0.023%. idiff exits 0
# within both (PASS), 1 over the second (WARNING), 2 over the first
# (FAILURE), more for a missing file or a size mismatch; CTest fails every
# status but 0. Both renders check their exit status and remove their image
# before they draw, so the comparison never reads a stale one. The
# tolerance fails the same dataset tile against the mesh drawn 1/30 s later
# along the path (frame 4: 23% of pixels over 32/255) and the dataset tile
# with one of its 40 leaves in view left out (2.2%).
find_program(TESSERA_IDIFF idiff REQUIRED)  # openimageio-tools, scripts/setup.sh
set(dataset_out ${CMAKE_CURRENT_BINARY_DIR}/dataset_out)
add_test(NAME tessera_render_dataset_setup
         COMMAND tessera-build plant:60000 -o ${dataset_out}/plant.tess --max-triangles-per-leaf 2000 --overwrite)
set_tests_properties(tessera_render_dataset_setup PROPERTIES FIXTURES_SETUP render_dataset LABELS "render")
add_test(NAME tessera_render_dataset_tile
         COMMAND ${expect_output} --fresh ${dataset_out}/tile2_dataset.png 0
                 "tile 2 [0-9]+x[0-9]+.*leaves at level 0, [2-9] passes"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json
                 --dataset ${dataset_out}/plant.tess --arena-mib 1 --tile 2
                 --path ${PROJECT_SOURCE_DIR}/config/paths/plant_orbit.path --frame 3 --rate 30
                 --output ${dataset_out}/tile2_dataset.png)
set_tests_properties(tessera_render_dataset_tile PROPERTIES FIXTURES_REQUIRED render_dataset
                     FIXTURES_SETUP render_dataset_images LABELS "render")
add_test(NAME tessera_render_dataset_mesh_tile
         COMMAND ${expect_output} --fresh ${dataset_out}/tile2_mesh.png 0 "tile 2 [0-9]+x[0-9]+.*60000 triangles drawn"
                 $<TARGET_FILE:tessera-render> --wall ${PROJECT_SOURCE_DIR}/config/wall_2x2_small.json
                 --triangles 60000 --tile 2 --path ${PROJECT_SOURCE_DIR}/config/paths/plant_orbit.path --frame 3
                 --rate 30 --output ${dataset_out}/tile2_mesh.png)
set_tests_properties(tessera_render_dataset_mesh_tile PROPERTIES FIXTURES_SETUP render_dataset_images LABELS "render")
add_test(NAME tessera_render_dataset_matches_mesh
         COMMAND ${TESSERA_IDIFF} -fail 0.126 -failpercent 0.2 -warn 0.0079 -warnpercent 0.5
                 ${dataset_out}/tile2_dataset.png ${dataset_out}/tile2_mesh.png)
set_tests_properties(tessera_render_dataset_matches_mesh PROPERTIES FIXTURES_REQUIRED render_dataset_images
                     LABELS "render")

# Stored reference images (reference/*.png): tessera-render draws a few small
# scenes that need nothing outside the repository, each compared with its
# stored image; at most 0.1% of the pixels may be off by more than 2/255 (the
# measurement behind it is in test_reference_images.py). The one render test
# whose reference is not drawn during the test, so a change to what every
# path draws (the lighting, the normal rule) fails it.
# scripts/record_references.sh re-records them and prints what changed.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_program(TESSERA_IDIFF idiff REQUIRED)  # openimageio-tools, scripts/setup.sh
add_test(NAME render_reference_images
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_reference_images.py
                 --bin $<TARGET_FILE_DIR:tessera-render> --idiff ${TESSERA_IDIFF}
                 --out ${PROJECT_BINARY_DIR}/test-output/render_reference_images)
set_tests_properties(render_reference_images PROPERTIES LABELS "render" TIMEOUT 300 SKIP_RETURN_CODE 77)

# The ray tracer against the GL renderer: tessera-render --renderer embree and
# --renderer gl of the same scenes and frames (the plant's whole wall outside
# and inside, one tile, a mesh with vertex colours; datasets of them), at most 0.5% of the
# pixels over 0.05 apart, and a different frame far outside that
# (test_traced_images.py says where they differ and why); out of core, the
# node tracer against the node renderer on datasets built from those scenes.
add_test(NAME render_traced_images
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_traced_images.py
                 --bin $<TARGET_FILE_DIR:tessera-render> --idiff ${TESSERA_IDIFF} --source ${PROJECT_SOURCE_DIR}
                 --out ${PROJECT_BINARY_DIR}/test-output/render_traced_images)
set_tests_properties(render_traced_images PROPERTIES LABELS "render;raytrace" TIMEOUT 300 SKIP_RETURN_CODE 77)

# Levels of detail that meet without cracks: tessera-render --lod-error-px
# at 2, 4 and 8 px against every leaf at level 0, on the isosurface, the plant
# and the bunny (when ../shared is there): no background inside the finest
# silhouette (test_lod_seams.py).
add_test(NAME render_lod_seams
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_lod_seams.py
                 --bin $<TARGET_FILE_DIR:tessera-render> --source ${PROJECT_SOURCE_DIR}
                 --out ${PROJECT_BINARY_DIR}/test-output/render_lod_seams)
set_tests_properties(render_lod_seams PROPERTIES LABELS "render" TIMEOUT 300 SKIP_RETURN_CODE 77)

# tessera-render --config (the scene's look from a TOML file, as
# tessera-server reads it): the file's options equal the same on the command
# line, the command line overrides the file, a bad key is refused.
add_test(NAME tessera_render_config
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_render_config.sh $<TARGET_FILE:tessera-render>
                 $<TARGET_FILE:tessera-build> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/config_out)
set_tests_properties(tessera_render_config PROPERTIES LABELS "render")
