# libFuzzer targets (clang only): configure with
#   CXX=clang++ cmake -B build-fuzz -DTILELOC_FUZZ=ON -DTILELOC_SANITIZE=ON -DTILELOC_BUILD_TESTS=OFF
# and run e.g. build-fuzz/fuzz/fuzz_records -max_total_time=60 tests/fuzz/corpus/records
file(GLOB TILELOC_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${TILELOC_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE tileloc::tileloc)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
