# The one OpenGL renderer (tile servers, reference renderer, and later the
# builder's visibility coefficients) and its platform layer. CMake picks the
# platform implementation files; the renderer itself has no #ifdefs. The
# ray-traced tiles take two things from here: the back-face rule and a
# framebuffer that shows an image made on the CPU.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
set(platform_sources platform_egl.cpp platform_none.cpp)
set(platform_libs OpenGL::EGL)
if(TESSERA_WITH_GLFW)
  find_package(glfw3 3.3 REQUIRED)
  list(APPEND platform_sources platform_glfw.cpp)
  list(APPEND platform_libs glfw)
else()
  list(APPEND platform_sources platform_glfw_absent.cpp)
endif()

add_library(tessera_render STATIC
  gl_common.cpp
  back_faces.cpp
  image_framebuffer.cpp
  scene_renderer.cpp
  chunker.cpp
  range_allocator.cpp
  node_renderer.cpp
  point_renderer.cpp
  box_visibility.cpp
  ${platform_sources}
)
target_compile_definitions(tessera_render PUBLIC GL_GLEXT_PROTOTYPES)
target_link_libraries(tessera_render
  PUBLIC tessera_common tessera_dataset OpenGL::OpenGL
  PRIVATE ${platform_libs} tessera_warnings)
