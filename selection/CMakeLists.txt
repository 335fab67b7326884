# Choosing what one tile draws (issue 4): frustum and normal-cone culling,
# screen-space-error level of detail, the approximate (PLP) and conservative
# (cPLP) visibility fronts, residency fallback, and camera prediction for
# prefetching. CPU only: no GL and no threads of its own.
add_library(tessera_selection STATIC
  lod.cpp
  box_frustum.cpp
  normal_cone.cpp
  selection_view.cpp
  selector.cpp
  selector_rays.cpp
  camera_predictor.cpp
)
target_link_libraries(tessera_selection
  PUBLIC tessera_dataset
  PRIVATE tessera_warnings)
