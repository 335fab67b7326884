# A projector's final pass: edge blending where projectors overlap, warping,
# blend masks from calibration tools. On the CPU, from the wall file alone,
# so every renderer's tiles (GL or ray-traced) and the captures share it.
add_library(tessera_projector STATIC blend.cpp warp.cpp final_pass.cpp)
target_link_libraries(tessera_projector
  PUBLIC tessera_common
  PRIVATE tessera_image_io nlohmann_json::nlohmann_json tessera_warnings)
