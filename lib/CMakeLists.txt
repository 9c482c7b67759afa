# The library, one static library per stage (lib/tileloc/<stage>/), each linking only the stages
# upstream of it, so that a dependency against the pipeline's direction fails to link:
#   core <- io <- plot <- calib <- plan <- match <- cred <- track
#   io <- capture;  io <- motion <- cred, track, fuse;  cred <- fuse;  calib <- sim
# `tileloc` is all of them (what the tools, tests and benchmarks link); tileloc_tool, the tools'
# shared command-line code, is apart so that CLI11 is not a dependency of the algorithms.
# Sources are picked up by glob: adding a file to a stage's folder adds it to the stage.
set(TILELOC_STAGES core io plot calib capture plan motion match cred track fuse sim)
set(TILELOC_DEPS_core)
set(TILELOC_DEPS_io core)
set(TILELOC_DEPS_plot io)
set(TILELOC_DEPS_calib core io plot)
set(TILELOC_DEPS_capture core io)
set(TILELOC_DEPS_plan core io calib)
set(TILELOC_DEPS_motion core io)
set(TILELOC_DEPS_match core io calib plan)
set(TILELOC_DEPS_cred core io plot motion match)
set(TILELOC_DEPS_track core io motion match cred)
set(TILELOC_DEPS_fuse core io plot motion cred)
set(TILELOC_DEPS_sim core io calib)

set(TILELOC_STAGE_TARGETS)
foreach(stage ${TILELOC_STAGES})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tileloc/${stage}/*.cpp)
  add_library(tileloc_${stage} STATIC ${sources})
  add_library(tileloc::${stage} ALIAS tileloc_${stage})
  foreach(dep ${TILELOC_DEPS_${stage}})
    target_link_libraries(tileloc_${stage} PUBLIC tileloc_${dep})
  endforeach()
  list(APPEND TILELOC_STAGE_TARGETS tileloc_${stage})
endforeach()
set(TILELOC_STAGE_TARGETS ${TILELOC_STAGE_TARGETS} PARENT_SCOPE)

target_include_directories(tileloc_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(tileloc_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(tileloc_core PUBLIC ${OpenCV_LIBS} Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(tileloc_core PUBLIC TILELOC_SHARE_DIR="${CMAKE_INSTALL_FULL_DATADIR}/tileloc"
  TILELOC_SOURCE_SHARE_DIR="${CMAKE_SOURCE_DIR}/share/tileloc")
target_link_libraries(tileloc_capture PUBLIC PkgConfig::DC1394)
# ROS bag support (cmake/TilelocRosbag.cmake): the *_ros.cpp units of io (the bag writer) and
# capture (the bag reader) are the ones that see ROS's headers and link its libraries.
foreach(stage io capture)
  file(GLOB ros_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tileloc/${stage}/*_ros.cpp)
  tileloc_rosbag_sources(tileloc_${stage} ${ros_sources})
endforeach()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/tileloc/core/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/tileloc/core/version.hpp @ONLY)

add_library(tileloc INTERFACE)
add_library(tileloc::tileloc ALIAS tileloc)
target_link_libraries(tileloc INTERFACE ${TILELOC_STAGE_TARGETS})

install(TARGETS tileloc ${TILELOC_STAGE_TARGETS} EXPORT tilelocTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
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
install(TARGETS tileloc_tool EXPORT tilelocTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
