# libFuzzer targets (clang only): configure with
#   CXX=clang++ cmake -B build-asan -DTILELOC_FUZZ=ON -DTILELOC_SANITIZE=ON
# and run e.g. build-asan/fuzz/fuzz_records -max_total_time=60 tests/fuzz/corpus/records
# (.ci/fuzz.sh runs every target). The library itself gets the coverage instrumentation
# (-fsanitize=fuzzer-no-link) so that libFuzzer is guided by the parsers' branches, not only by
# the targets' own code; the tools and unit tests linked against it still work (the sanitizer
# runtime provides the coverage callbacks), so one sanitizer build serves .ci/sanitize.sh too.
foreach(t ${TILELOC_STAGE_TARGETS} tileloc_tool)
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()
file(GLOB TILELOC_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${TILELOC_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE tileloc::tool)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
