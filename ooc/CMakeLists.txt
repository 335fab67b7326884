# The out-of-core geometry cache and its fetch threads: decoded node levels
# under a byte budget, read from a dataset on demand and by prefetch. No GL:
# uploading to the GPU belongs to render/.
add_library(tessera_ooc STATIC
  geometry_cache.cpp
  geometry_fetcher.cpp
)
target_link_libraries(tessera_ooc
  PUBLIC tessera_dataset tessera_common Threads::Threads
  PRIVATE tessera_warnings)
