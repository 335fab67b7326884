# Point datasets: the PCA-split cluster hierarchy of seed 003 (clustering and
# representatives) and the point-cloud builder.
add_library(tessera_points STATIC
  pca_clusters.cpp
)
target_link_libraries(tessera_points PUBLIC tessera_common PRIVATE tessera_warnings)
