# The layout's rules: each file includes only the libraries its target links
# (scripts/check_includes.py, checked on small trees of its own first).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME layout_include_rules COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_check_includes.py)
set_tests_properties(layout_include_rules PROPERTIES
  ENVIRONMENT "TESSERA_SOURCE_DIR=${PROJECT_SOURCE_DIR}" TIMEOUT 120 LABELS layout)
