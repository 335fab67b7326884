# The ray-traced tile renderer (Embree 3 on the CPU): a mesh in memory drawn
# with the GL renderers' lighting, for render nodes without GPUs. No GL, EGL
# or MPI; Embree (and the TBB it runs its builds on) stays private.
find_package(embree 3 REQUIRED)
add_library(tessera_raytrace STATIC
  mesh_tracer.cpp
  thread_pool.cpp
  tile_trace.cpp
  trace_device.cpp
)
target_link_libraries(tessera_raytrace
  PUBLIC tessera_common Threads::Threads
  PRIVATE embree tessera_warnings)
