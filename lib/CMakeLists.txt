# The library: every algorithm of the suite lives here. Sources are picked up by glob so that
# adding a module is adding its files.
file(GLOB TILELOC_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tileloc/*.cpp)
add_library(tileloc STATIC ${TILELOC_LIB_SOURCES})
add_library(tileloc::tileloc ALIAS tileloc)
target_include_directories(tileloc PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(tileloc SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(tileloc PUBLIC ${OpenCV_LIBS} Eigen3::Eigen CLI11::CLI11 nlohmann_json::nlohmann_json
  PkgConfig::DC1394 Threads::Threads)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/tileloc/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/tileloc/version.hpp @ONLY)
target_compile_definitions(tileloc PUBLIC TILELOC_SHARE_DIR="${CMAKE_INSTALL_FULL_DATADIR}/tileloc"
  TILELOC_SOURCE_SHARE_DIR="${CMAKE_SOURCE_DIR}/share/tileloc")
install(TARGETS tileloc EXPORT tilelocTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY tileloc/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tileloc FILES_MATCHING PATTERN "*.hpp")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/tileloc/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tileloc)
install(EXPORT tilelocTargets NAMESPACE tileloc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tileloc)
# The matcher's edge-pair loop and the photometric refinement's pixel loops carry `omp simd`
# reductions (SIMD only, no OpenMP runtime); GCC's -O2 cost model ("very cheap") leaves them
# scalar, the dynamic one vectorizes them (clang, used by the sanitizer build, has no such flag).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/tileloc/match.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tileloc/photometric.cpp PROPERTIES
  COMPILE_OPTIONS "-fopenmp-simd;$<$<CXX_COMPILER_ID:GNU>:-fvect-cost-model=dynamic>")
