# The ray-traced tile renderers (Embree 3 on the CPU), for render nodes
# without GPUs: a mesh in memory (MeshTracer) and node levels of a dataset
# out of core (LevelScene, NodeTracer), drawn with the GL renderers'
# lighting. No GL, EGL or MPI; Embree (and the TBB it runs its builds on)
# stays private. The dataset library is linked for its decoded levels.
find_package(embree 3 REQUIRED)
add_library(tessera_raytrace STATIC
  level_scene.cpp
  mesh_tracer.cpp
  node_tracer.cpp
  thread_pool.cpp
  tile_trace.cpp
  trace_device.cpp
)
target_link_libraries(tessera_raytrace
  PUBLIC tessera_dataset tessera_common Threads::Threads
  PRIVATE embree tessera_warnings)
