# The configure step itself, run on this source tree in a scratch directory:
# OpenMPI-style wrappers first on PATH must not stop it, and it must name
# MPICH. Configure only, no build: a few seconds.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME build_configure_openmpi_first
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_configure_openmpi.py)
set_tests_properties(build_configure_openmpi_first PROPERTIES
  ENVIRONMENT "TESSERA_SOURCE_DIR=${PROJECT_SOURCE_DIR};TESSERA_CMAKE=${CMAKE_COMMAND};TESSERA_C_COMPILER=${CMAKE_C_COMPILER};TESSERA_CXX_COMPILER=${CMAKE_CXX_COMPILER};PYTHONUNBUFFERED=1"
  TIMEOUT 300 SKIP_RETURN_CODE 77 LABELS build)
