find_package(GTest REQUIRED)
include(GoogleTest)

# tessera_add_mpi_test(NAME <name> RANKS <n> COMMAND <cmd...>): registers a test
# that needs <n> MPI ranks, launched with the mpiexec of the MPI the build found.
function(tessera_add_mpi_test)
  cmake_parse_arguments(T "" "NAME;RANKS" "COMMAND" ${ARGN})
  add_test(NAME ${T_NAME} COMMAND ${T_COMMAND})
  set_tests_properties(${T_NAME} PROPERTIES PROCESSORS ${T_RANKS} LABELS "mpi;ranks=${T_RANKS}")
endfunction()

add_subdirectory(common)
add_subdirectory(preprocess)
add_subdirectory(builder)
add_subdirectory(server)
add_subdirectory(ooc)
add_subdirectory(selection)
add_subdirectory(client)
add_subdirectory(dataset)
add_subdirectory(mpi)
add_subdirectory(integration)
add_subdirectory(fuzz)
add_subdirectory(configure)
add_subdirectory(docs)
