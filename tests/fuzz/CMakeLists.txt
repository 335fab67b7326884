# Fuzz targets (one fuzz_<name>.cpp per target, each defining
# LLVMFuzzerTestOneInput). Every build replays the stored inputs: each target
# is linked with replay_main.cpp into fuzz_replay_<name> and registered as the
# test fuzz_replay_<name>, which runs every file of corpus/<name>/ (which
# must exist) and regressions/<name>/ (where there is one) through it. With TESSERA_FUZZ (clang), the same sources
# are also linked with libFuzzer into fuzz_<name> (scripts/fuzz.sh runs them).
set(tessera_fuzz_targets protocol ply obj stl wall_config camera_path hierarchy cells payload dataset_reader
  point_payload hdf5_plan)
set(tessera_fuzz_libs_protocol tessera_common)
set(tessera_fuzz_libs_ply tessera_input)
set(tessera_fuzz_libs_obj tessera_input)
set(tessera_fuzz_libs_stl tessera_input)
set(tessera_fuzz_libs_wall_config tessera_common)
set(tessera_fuzz_libs_camera_path tessera_common)
set(tessera_fuzz_libs_hierarchy tessera_dataset)
set(tessera_fuzz_libs_cells tessera_dataset)
set(tessera_fuzz_libs_payload tessera_dataset)
set(tessera_fuzz_libs_dataset_reader tessera_dataset)
set(tessera_fuzz_libs_point_payload tessera_dataset)
set(tessera_fuzz_libs_hdf5_plan tessera_input)

add_library(tessera_fuzz_util STATIC fuzz_util.cpp)
target_include_directories(tessera_fuzz_util PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(tessera_fuzz_util PRIVATE tessera_warnings)

foreach(t IN LISTS tessera_fuzz_targets)
  add_executable(fuzz_replay_${t} fuzz_${t}.cpp replay_main.cpp)
  target_link_libraries(fuzz_replay_${t} PRIVATE ${tessera_fuzz_libs_${t}} tessera_fuzz_util tessera_warnings)
  add_test(NAME fuzz_replay_${t}
           COMMAND fuzz_replay_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}
                   --optional ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
  set_tests_properties(fuzz_replay_${t} PROPERTIES LABELS "fuzz" TIMEOUT 300)
  if(TESSERA_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_link_libraries(fuzz_${t} PRIVATE ${tessera_fuzz_libs_${t}} tessera_fuzz_util tessera_warnings)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()

# Regenerates the seed corpus: cmake --build <dir> --target tessera_fuzz_corpus
add_executable(tessera_fuzz_make_corpus EXCLUDE_FROM_ALL make_corpus.cpp
               ${PROJECT_SOURCE_DIR}/tests/dataset/dataset_test_util.cpp)
find_package(meshoptimizer REQUIRED)
target_link_libraries(tessera_fuzz_make_corpus PRIVATE
  tessera_dataset tessera_input tessera_fuzz_util meshoptimizer::meshoptimizer tessera_warnings)
add_custom_target(tessera_fuzz_corpus
  COMMAND tessera_fuzz_make_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus ${PROJECT_SOURCE_DIR}
  DEPENDS tessera_fuzz_make_corpus)
