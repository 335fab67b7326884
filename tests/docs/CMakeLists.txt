# The documentation against the tree: relative links resolve, and every
# option of the programs' --help is in docs/configuration.md.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME docs_links_and_options COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_docs.py)
set_tests_properties(docs_links_and_options PROPERTIES
  ENVIRONMENT "TESSERA_SOURCE_DIR=${PROJECT_SOURCE_DIR};TESSERA_BUILD_DIR=${PROJECT_BINARY_DIR}"
  TIMEOUT 120 LABELS docs)
