add_executable(test_common
  wall_frustum_test.cpp
  wall_config_test.cpp
  tracked_eye_test.cpp
  protocol_test.cpp
  camera_path_test.cpp
  camera_fit_test.cpp
  thumbnail_factor_test.cpp
  crease_normals_test.cpp
  image_test.cpp
  surface_distance_test.cpp
)
target_link_libraries(test_common PRIVATE tessera_image_io tessera_common GTest::gtest_main tessera_warnings)
gtest_discover_tests(test_common DISCOVERY_TIMEOUT 60)
target_compile_definitions(test_common PRIVATE TESSERA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
