cmake_minimum_required(VERSION 3.22)
project(Tessera VERSION 0.1.0 LANGUAGES C CXX)

# ---- Options (all of them, in one place) ----------------------------------
option(TESSERA_BUILD_TESTS "Build the test suite" ON)
option(TESSERA_WITH_GLFW "Build the GLFW window platform (needs X11)" ON)
option(TESSERA_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(TESSERA_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; instruments every target)" OFF)
# all: servers, builder, client, tests, benchmarks (needs MPICH and EGL).
# client: tessera-client alone, for a laptop that drives a wall: no MPI, EGL
# or dataset libraries, no tests (they start servers).
set(TESSERA_PARTS all CACHE STRING "What to build: all, or client (tessera-client alone, no MPI or EGL)")
set_property(CACHE TESSERA_PARTS PROPERTY STRINGS all client)
if(NOT TESSERA_PARTS MATCHES "^(all|client)$")
  message(FATAL_ERROR "TESSERA_PARTS=${TESSERA_PARTS} is not one of: all, client")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# Assertions stay on in every build type: they are the programmer-error channel.
string(REPLACE "-DNDEBUG" "" CMAKE_CXX_FLAGS_RELWITHDEBINFO "${CMAKE_CXX_FLAGS_RELWITHDEBINFO}")
# RelWithDebInfo keeps line tables only (-g1): backtraces, perf and the
# sanitizers still name file and line, and the tree builds in three quarters
# of the time full debug information takes (a Debug build has all of it).
# (Only a bare -g: flags a user set, -g1 or -g3 included, stay as they are.)
string(REGEX REPLACE "(^| )-g( |$)" "\\1-g1\\2" CMAKE_CXX_FLAGS_RELWITHDEBINFO "${CMAKE_CXX_FLAGS_RELWITHDEBINFO}")
string(REGEX REPLACE "(^| )-g( |$)" "\\1-g1\\2" CMAKE_C_FLAGS_RELWITHDEBINFO "${CMAKE_C_FLAGS_RELWITHDEBINFO}")
string(REPLACE "-DNDEBUG" "" CMAKE_CXX_FLAGS_RELEASE "${CMAKE_CXX_FLAGS_RELEASE}")

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Warnings for the project's own targets only.
add_library(tessera_warnings INTERFACE)
target_compile_options(tessera_warnings INTERFACE -Wall -Wextra -Wshadow)
if(TESSERA_SANITIZE)
  target_compile_options(tessera_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(tessera_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(TESSERA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TESSERA_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(glm REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
if(TESSERA_PARTS STREQUAL "all")
  # MPICH whatever mpicxx and mpiexec on PATH are; sets TESSERA_MPIEXEC.
  include(cmake/TesseraMPI.cmake)
else()
  message(STATUS "Parts: client: tessera-client alone (no servers, builder, benchmarks or tests)")
endif()

# One folder a library (docs/architecture.md); a folder includes only the
# headers of the libraries its target links (scripts/check_includes.py).
add_subdirectory(common)
add_subdirectory(image_io)
add_subdirectory(auth)
if(TESSERA_PARTS STREQUAL "all")
  add_subdirectory(projector)
  add_subdirectory(dataset)
  add_subdirectory(input)
  add_subdirectory(render)
  add_subdirectory(raytrace)
  add_subdirectory(builder)
  add_subdirectory(points)
  add_subdirectory(selection)
  add_subdirectory(ooc)
  add_subdirectory(server)
  add_subdirectory(tools)
endif()
add_subdirectory(client)
if(TESSERA_PARTS STREQUAL "all")
  add_subdirectory(bench)
  if(TESSERA_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
  endif()
endif()
