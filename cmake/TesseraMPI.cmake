# MPICH for the tile servers, whatever `mpicxx` and `mpiexec` on PATH are.
# On Debian /usr/bin/mpicxx, mpicc, mpirun and mpiexec are alternatives links
# that turn to OpenMPI's as soon as openmpi-bin is installed (ParaView pulls it
# in). Without libopenmpi-dev that wrapper names an include directory that
# does not exist and FindMPI stops the configure; with it, a build against
# MPICH started by OpenMPI's mpiexec runs N singletons that each believe they
# are rank 0 of 1. So FindMPI is given MPICH's own wrappers and launcher by
# name (mpicxx.mpich, mpicc.mpich, mpiexec.mpich), and what it finds is
# checked to be MPICH, library and launcher both.
#
# Input: MPI_CXX_COMPILER and MPIEXEC_EXECUTABLE, when given, are used as they
# are (another MPICH install) and checked like the rest.
# Output: the MPI::MPI_CXX target and TESSERA_MPIEXEC (cache), the launcher
# that scripts/run_wall.sh, the tests and the benchmarks use.

string(CONCAT _tessera_mpich_help
  "Tessera's tile servers are built with MPICH. On Debian or Ubuntu: "
  "apt-get install mpich libmpich-dev (scripts/setup.sh installs it). Another "
  "MPICH: -DMPI_CXX_COMPILER=/path/to/mpicxx -DMPIEXEC_EXECUTABLE=/path/to/mpiexec. "
  "A machine that only runs the client needs no MPI: -DTESSERA_PARTS=client.")

if(CMAKE_DISABLE_FIND_PACKAGE_MPI)
  message(FATAL_ERROR "MPI is hidden (CMAKE_DISABLE_FIND_PACKAGE_MPI), but "
    "TESSERA_PARTS=${TESSERA_PARTS} builds the tile servers. ${_tessera_mpich_help}")
endif()

# MPICH's own names first (Debian, Ubuntu), then the prefixes where
# Fedora and openSUSE keep MPICH's wrappers under their plain names.
set(_tessera_mpich_prefixes /usr/lib64/mpich/bin /usr/lib/mpich/bin /usr/lib64/mpi/gcc/mpich/bin)
if(NOT MPI_CXX_COMPILER)
  find_program(TESSERA_MPICH_CXX NAMES mpicxx.mpich DOC "MPICH's C++ compiler wrapper")
  if(NOT TESSERA_MPICH_CXX)
    find_program(TESSERA_MPICH_CXX NAMES mpicxx PATHS ${_tessera_mpich_prefixes} NO_DEFAULT_PATH)
  endif()
  if(NOT TESSERA_MPICH_CXX)
    list(JOIN _tessera_mpich_prefixes ", " _tessera_where)
    message(FATAL_ERROR "MPICH not found: no mpicxx.mpich on PATH nor mpicxx in "
      "${_tessera_where}. ${_tessera_mpich_help}")
  endif()
  set(MPI_CXX_COMPILER ${TESSERA_MPICH_CXX} CACHE FILEPATH "MPI compiler for CXX (MPICH's)")
  get_filename_component(_tessera_mpich_bin ${TESSERA_MPICH_CXX} DIRECTORY)
  find_program(TESSERA_MPICH_C NAMES mpicc.mpich mpicc HINTS ${_tessera_mpich_bin} NO_DEFAULT_PATH)
  if(TESSERA_MPICH_C AND NOT MPI_C_COMPILER)
    set(MPI_C_COMPILER ${TESSERA_MPICH_C} CACHE FILEPATH "MPI compiler for C (MPICH's)")
  endif()
endif()
if(NOT MPIEXEC_EXECUTABLE)
  get_filename_component(_tessera_mpich_bin ${MPI_CXX_COMPILER} DIRECTORY)
  find_program(TESSERA_MPICH_MPIEXEC NAMES mpiexec.mpich mpiexec.hydra
    HINTS ${_tessera_mpich_bin} DOC "MPICH's launcher")
  if(NOT TESSERA_MPICH_MPIEXEC)
    find_program(TESSERA_MPICH_MPIEXEC NAMES mpiexec PATHS ${_tessera_mpich_bin} NO_DEFAULT_PATH)
  endif()
  if(NOT TESSERA_MPICH_MPIEXEC)
    message(FATAL_ERROR "MPICH's launcher not found: no mpiexec.mpich or mpiexec.hydra "
      "on PATH nor mpiexec beside ${MPI_CXX_COMPILER}. ${_tessera_mpich_help}")
  endif()
  set(MPIEXEC_EXECUTABLE ${TESSERA_MPICH_MPIEXEC} CACHE FILEPATH "Executable for running MPI programs (MPICH's)")
endif()

set(MPI_DETERMINE_LIBRARY_VERSION TRUE)
find_package(MPI COMPONENTS CXX)
if(NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "MPICH's C++ wrapper ${MPI_CXX_COMPILER} does not build an MPI "
    "program (see the FindMPI messages above). ${_tessera_mpich_help}")
endif()

# The library: MPI_Get_library_version says "MPICH Version: 4.0.2 ...".
if(NOT MPI_CXX_LIBRARY_VERSION_STRING MATCHES "MPICH Version:[ \t]*([^ \t\r\n]+)")
  string(REGEX REPLACE "[\r\n].*" "" _tessera_mpi_first_line "${MPI_CXX_LIBRARY_VERSION_STRING}")
  message(FATAL_ERROR "MPI_CXX_COMPILER=${MPI_CXX_COMPILER} is not MPICH: its library says "
    "\"${_tessera_mpi_first_line}\". Configure with -UMPI_CXX_COMPILER to let it find "
    "MPICH's own wrapper (mpicxx.mpich), or name one. ${_tessera_mpich_help}")
endif()
set(_tessera_mpich_version ${CMAKE_MATCH_1})

# The launcher: MPICH's is Hydra ("HYDRA build details: ... Version: 4.0.2").
execute_process(COMMAND ${MPIEXEC_EXECUTABLE} --version
  OUTPUT_VARIABLE _tessera_mpiexec_says ERROR_VARIABLE _tessera_mpiexec_says TIMEOUT 20)
if(NOT _tessera_mpiexec_says MATCHES "HYDRA")
  string(REGEX REPLACE "[\r\n].*" "" _tessera_mpiexec_says "${_tessera_mpiexec_says}")
  message(FATAL_ERROR "MPIEXEC_EXECUTABLE=${MPIEXEC_EXECUTABLE} is not MPICH's launcher "
    "(Hydra): `--version` says \"${_tessera_mpiexec_says}\"; it would start singletons "
    "of a build against MPICH. Configure with -UMPIEXEC_EXECUTABLE to let it find "
    "mpiexec.mpich, or name MPICH's. ${_tessera_mpich_help}")
endif()

# A launcher given as the generic /usr/bin/mpiexec (an earlier configure's
# cache) is recorded by MPICH's own name when that is the same program: the
# generic link turns to OpenMPI's when openmpi-bin is installed.
set(_tessera_mpiexec ${MPIEXEC_EXECUTABLE})
get_filename_component(_tessera_mpiexec_dir ${MPIEXEC_EXECUTABLE} DIRECTORY)
if(EXISTS ${_tessera_mpiexec_dir}/mpiexec.mpich)
  file(REAL_PATH ${MPIEXEC_EXECUTABLE} _tessera_mpiexec_real)
  file(REAL_PATH ${_tessera_mpiexec_dir}/mpiexec.mpich _tessera_mpiexec_mpich_real)
  if(_tessera_mpiexec_real STREQUAL _tessera_mpiexec_mpich_real)
    set(_tessera_mpiexec ${_tessera_mpiexec_dir}/mpiexec.mpich)
  endif()
endif()
set(TESSERA_MPIEXEC ${_tessera_mpiexec} CACHE INTERNAL "mpiexec matching the MPI we built with")
message(STATUS "MPI: MPICH ${_tessera_mpich_version} (MPI ${MPI_CXX_VERSION}), "
  "wrapper ${MPI_CXX_COMPILER}, launcher ${TESSERA_MPIEXEC}")
