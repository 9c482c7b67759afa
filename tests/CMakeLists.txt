# One doctest unit-test binary (tests/unit/*.cpp) and end-to-end CLI tests (tests/cli/*.sh),
# all registered in CTest.
file(GLOB TILELOC_UNIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(tileloc_unit ${TILELOC_UNIT_SOURCES})
target_link_libraries(tileloc_unit PRIVATE tileloc::tool doctest::doctest)
target_compile_definitions(tileloc_unit PRIVATE TILELOC_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
include(${doctest_DIR}/doctest.cmake)
doctest_discover_tests(tileloc_unit PROPERTIES LABELS unit)

# CLI tests: each script gets the tools' directory and a scratch directory of its own.
# Exit code 77 = skipped (e.g. no camera).
file(GLOB TILELOC_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_*.sh)
foreach(script ${TILELOC_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli.${name} COMMAND bash ${script})
  set_tests_properties(cli.${name} PROPERTIES
    LABELS cli SKIP_RETURN_CODE 77 TIMEOUT 600
    ENVIRONMENT "TILELOC_BIN=${CMAKE_BINARY_DIR}/bin;TILELOC_SRC=${CMAKE_SOURCE_DIR};TILELOC_SCRATCH=${CMAKE_CURRENT_BINARY_DIR}/scratch/${name};TILELOC_SHARE=${CMAKE_SOURCE_DIR}/share/tileloc")
endforeach()

# board_picks (tests/tools): the real-photo test's corner finder, a test utility and not a tool;
# it needs OpenCV's calib3d (cv::findChessboardCornersSB), which the library does not.
find_package(OpenCV 4.5 QUIET COMPONENTS core imgproc imgcodecs calib3d)
if(OpenCV_FOUND)
  add_executable(board_picks ${CMAKE_CURRENT_SOURCE_DIR}/tools/board_picks.cpp)
  target_include_directories(board_picks SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(board_picks PRIVATE ${OpenCV_LIBS})
endif()
