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
