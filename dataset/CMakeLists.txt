# The dataset format: hierarchy and payload codecs, writer and untrusted
# reader (docs/dataset_format.md). No GL, MPI or Asio.
find_package(meshoptimizer REQUIRED)
find_package(zstd REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)

add_library(tessera_dataset STATIC
  sample_directions.cpp
  hierarchy_codec.cpp
  payload_codec.cpp
  point_payload.cpp
  dataset_writer.cpp
  dataset_reader.cpp
  octree_cells.cpp
  level_deviation.cpp
)
target_link_libraries(tessera_dataset
  PUBLIC tessera_common
  PRIVATE meshoptimizer::meshoptimizer zstd::libzstd_shared PkgConfig::XXHASH tessera_warnings)
