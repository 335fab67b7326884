# Point datasets: the PCA-split cluster hierarchy of seed 003 (clustering and
# representatives) and the point-cloud builder.
add_library(tessera_points STATIC
  pca_clusters.cpp
  point_builder.cpp
)
target_link_libraries(tessera_points
  PUBLIC tessera_common tessera_input
  PRIVATE tessera_builder tessera_dataset tessera_warnings)
