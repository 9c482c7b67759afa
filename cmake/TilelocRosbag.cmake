# ROS bag support (tilecap --replay RUN.bag, tilefuse --bag-out): ROS 1's bag storage library and
# message headers as Debian 12 packages them. TILELOC_ROSBAG=AUTO builds it when they are all
# there, ON requires them, OFF leaves it out (the bag options then exit 5 saying how to get it).
# Sets TILELOC_HAVE_ROSBAG and, when on, TILELOC_ROSBAG_INCLUDE_DIRS and TILELOC_ROSBAG_LIBRARIES.
set(TILELOC_ROSBAG AUTO CACHE STRING "ROS bag support: AUTO (when the packages are installed), ON or OFF")
set_property(CACHE TILELOC_ROSBAG PROPERTY STRINGS AUTO ON OFF)
set(TILELOC_ROSBAG_PACKAGES "librosbag-storage-dev libsensor-msgs-dev libnav-msgs-dev")
set(TILELOC_HAVE_ROSBAG OFF)
if(TILELOC_ROSBAG STREQUAL "OFF")
  message(STATUS "tileloc: ROS bag support off (TILELOC_ROSBAG=OFF)")
else()
  # rosbag/bag.h includes pluginlib's and class_loader's headers, which Debian installs one level
  # down (ROS 2 layout); no usable pkg-config or CMake package ships (rosbag_storage.pc requires a
  # pluginlib.pc that does not exist), so the pieces are found one by one (rcutils, rcpputils and
  # ament_index_cpp are what pluginlib's headers include in turn).
  find_path(TILELOC_ROSBAG_INCLUDE rosbag/bag.h)
  find_path(TILELOC_SENSOR_MSGS_INCLUDE sensor_msgs/Image.h)
  find_path(TILELOC_NAV_MSGS_INCLUDE nav_msgs/Odometry.h)
  find_path(TILELOC_PLUGINLIB_INCLUDE pluginlib/class_loader.hpp PATH_SUFFIXES pluginlib)
  find_path(TILELOC_CLASS_LOADER_INCLUDE class_loader/class_loader.hpp PATH_SUFFIXES class_loader)
  find_path(TILELOC_RCPPUTILS_INCLUDE rcpputils/shared_library.hpp PATH_SUFFIXES rcpputils)
  find_path(TILELOC_RCUTILS_INCLUDE rcutils/types.h PATH_SUFFIXES rcutils)
  find_path(TILELOC_AMENT_INDEX_INCLUDE ament_index_cpp/get_package_prefix.hpp PATH_SUFFIXES ament_index_cpp)
  set(_tileloc_rosbag_vars TILELOC_ROSBAG_INCLUDE TILELOC_SENSOR_MSGS_INCLUDE TILELOC_NAV_MSGS_INCLUDE
      TILELOC_PLUGINLIB_INCLUDE TILELOC_CLASS_LOADER_INCLUDE TILELOC_RCPPUTILS_INCLUDE TILELOC_RCUTILS_INCLUDE
      TILELOC_AMENT_INDEX_INCLUDE)
  set(_tileloc_rosbag_libs "")
  foreach(lib rosbag_storage roslz4 rostime cpp_common roscpp_serialization console_bridge boost_filesystem)
    find_library(TILELOC_LIB_${lib} ${lib})
    list(APPEND _tileloc_rosbag_vars TILELOC_LIB_${lib})
    list(APPEND _tileloc_rosbag_libs ${TILELOC_LIB_${lib}})
  endforeach()
  set(_tileloc_rosbag_missing "")
  foreach(v ${_tileloc_rosbag_vars})
    if(NOT ${v})
      list(APPEND _tileloc_rosbag_missing ${v})
    endif()
  endforeach()
  if(_tileloc_rosbag_missing STREQUAL "")
    set(TILELOC_HAVE_ROSBAG ON)
    set(TILELOC_ROSBAG_INCLUDE_DIRS ${TILELOC_ROSBAG_INCLUDE} ${TILELOC_SENSOR_MSGS_INCLUDE}
      ${TILELOC_NAV_MSGS_INCLUDE} ${TILELOC_PLUGINLIB_INCLUDE} ${TILELOC_CLASS_LOADER_INCLUDE}
      ${TILELOC_RCPPUTILS_INCLUDE} ${TILELOC_RCUTILS_INCLUDE} ${TILELOC_AMENT_INDEX_INCLUDE})
    set(TILELOC_ROSBAG_LIBRARIES ${_tileloc_rosbag_libs})
    message(STATUS "tileloc: ROS bag support on")
  elseif(TILELOC_ROSBAG STREQUAL "ON")
    message(FATAL_ERROR "TILELOC_ROSBAG=ON but ${_tileloc_rosbag_missing} not found: "
      "apt-get install -y ${TILELOC_ROSBAG_PACKAGES} (or configure with -DTILELOC_ROSBAG=OFF)")
  else()
    message(STATUS "tileloc: ROS bag support off (not found: ${_tileloc_rosbag_missing}; "
      "apt-get install -y ${TILELOC_ROSBAG_PACKAGES})")
  endif()
endif()

# The translation units that include ROS headers (*_ros.cpp): ROS 1's generated message headers
# use std::allocator<void>::rebind, which C++20 removed, so these few files are compiled as C++17
# (their interfaces use only standard types, so the rest of the suite stays C++20). Without ROS
# they compile to the functions that say how to enable bag support.
function(tileloc_rosbag_sources target)
  set_source_files_properties(${ARGN} TARGET_DIRECTORY ${target} PROPERTIES
    COMPILE_DEFINITIONS "TILELOC_HAVE_ROSBAG=$<BOOL:${TILELOC_HAVE_ROSBAG}>")
  if(TILELOC_HAVE_ROSBAG)
    # include paths on these files only, so that no other unit can include a ROS header
    # (the compiler's own directories, /usr/include among them, must not be repeated)
    set(dirs ${TILELOC_ROSBAG_INCLUDE_DIRS})
    list(REMOVE_DUPLICATES dirs)
    list(REMOVE_ITEM dirs ${CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES})
    set(isystem "")
    foreach(d ${dirs})
      list(APPEND isystem "-isystem" "${d}")
    endforeach()
    set_source_files_properties(${ARGN} TARGET_DIRECTORY ${target} PROPERTIES COMPILE_OPTIONS "-std=c++17;${isystem}")
    target_link_libraries(${target} PRIVATE ${TILELOC_ROSBAG_LIBRARIES})
  endif()
endfunction()
