# The layout's rules: each file includes only the libraries its target links
# (scripts/check_includes.py, checked on small trees of its own first), and
# every C and C++ file is laid out as .clang-format says (scripts/format.sh).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME layout_include_rules COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_check_includes.py)
find_program(TESSERA_CLANG_FORMAT NAMES clang-format-14 clang-format REQUIRED)  # scripts/setup.sh
add_test(NAME layout_format COMMAND ${PROJECT_SOURCE_DIR}/scripts/format.sh --check --clang-format ${TESSERA_CLANG_FORMAT})
set_tests_properties(layout_include_rules layout_format PROPERTIES
  ENVIRONMENT "TESSERA_SOURCE_DIR=${PROJECT_SOURCE_DIR}" TIMEOUT 120 LABELS layout)
