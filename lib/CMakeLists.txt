# The library: every algorithm of the suite lives here. Sources are picked up by glob so that
# adding a module is adding its files.
file(GLOB_RECURSE TILELOC_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tileloc/*.cpp)
list(FILTER TILELOC_LIB_SOURCES EXCLUDE REGEX "/tileloc/tool/")
add_library(tileloc STATIC ${TILELOC_LIB_SOURCES})
add_library(tileloc::tileloc ALIAS tileloc)
target_include_directories(tileloc PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(tileloc SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(tileloc PUBLIC ${OpenCV_LIBS} Eigen3::Eigen nlohmann_json::nlohmann_json
  PkgConfig::DC1394 Threads::Threads)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/tileloc/core/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/tileloc/core/version.hpp @ONLY)
target_compile_definitions(tileloc PUBLIC TILELOC_SHARE_DIR="${CMAKE_INSTALL_FULL_DATADIR}/tileloc"
  TILELOC_SOURCE_SHARE_DIR="${CMAKE_SOURCE_DIR}/share/tileloc")
install(TARGETS tileloc EXPORT tilelocTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY tileloc/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tileloc FILES_MATCHING PATTERN "*.hpp")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/tileloc/core/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tileloc/core)
install(EXPORT tilelocTargets NAMESPACE tileloc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tileloc)
# The matcher's edge-pair loop and the photometric refinement's pixel loops carry `omp simd`
# reductions (SIMD only, no OpenMP runtime); GCC's -O2 cost model ("very cheap") leaves them
# scalar, the dynamic one vectorizes them (clang, used by the sanitizer build, has no such flag).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/tileloc/match/match.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tileloc/match/photometric.cpp PROPERTIES
  COMPILE_OPTIONS "-fopenmp-simd;$<$<CXX_COMPILER_ID:GNU>:-fvect-cost-model=dynamic>")

# The tools' shared command-line code (option groups, run_tool, the exit-code mapping): its own
# target, so that CLI11 is a dependency of the tools, not of the algorithm library.
file(GLOB TILELOC_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tileloc/tool/*.cpp)
add_library(tileloc_tool STATIC ${TILELOC_TOOL_SOURCES})
add_library(tileloc::tool ALIAS tileloc_tool)
target_link_libraries(tileloc_tool PUBLIC tileloc::tileloc CLI11::CLI11)
