# Small programs beside the wall.
# tessera-render, the reference renderer: one process draws the whole wall, or
# one tile, of a scene in memory (rasterized or ray-traced) or of a dataset
# (every leaf at its finest level), into a file.
add_executable(tessera-render render_main.cpp)
target_link_libraries(tessera-render PRIVATE
  tessera_render tessera_raytrace tessera_selection tessera_input tessera_image_io tessera_common CLI11::CLI11
  tessera_warnings)
