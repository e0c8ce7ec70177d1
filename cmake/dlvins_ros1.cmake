# Debian's ROS 1 bag library (librosbag-storage-dev) without a ROS installation, as the imported
# target dlvins::ros1_bag_storage. roscpp_serialization, rostime, cpp_common and roslz4 come
# through their own (catkin-generated) CMake configs. rosbag_storage's config is not used: it
# find_package()s Debian's pluginlib, which is the ROS 2 (ament) one and runs ament's Python at
# configure time (it fails under a Python without ament_package, e.g. a pyenv one). Its library is
# found directly instead, with the include folders of the ROS 2 pluginlib headers that
# rosbag/bag.h includes (pluginlib, class_loader, rcpputils, rcutils, ament_index_cpp; headers
# only: the library itself links them).
find_package(roscpp_serialization REQUIRED CONFIG)
find_package(rostime REQUIRED CONFIG)
find_package(cpp_common REQUIRED CONFIG)
find_package(roslz4 REQUIRED CONFIG)
find_library(DLVINS_ROSBAG_STORAGE_LIBRARY rosbag_storage REQUIRED)
find_library(DLVINS_CONSOLE_BRIDGE_LIBRARY console_bridge REQUIRED)
find_path(DLVINS_ROSBAG_INCLUDE_DIR rosbag/bag.h REQUIRED)
set(_dlvins_ros1_include_dirs ${DLVINS_ROSBAG_INCLUDE_DIR})
foreach(_pair "pluginlib;pluginlib/class_loader.hpp" "class_loader;class_loader/class_loader.hpp"
              "rcpputils;rcpputils/shared_library.hpp" "rcutils;rcutils/types.h"
              "ament_index_cpp;ament_index_cpp/get_package_prefix.hpp")
  list(GET _pair 0 _dir)
  list(GET _pair 1 _header)
  find_path(DLVINS_ROS1_${_dir}_INCLUDE_DIR ${_header} PATH_SUFFIXES ${_dir} REQUIRED)
  list(APPEND _dlvins_ros1_include_dirs ${DLVINS_ROS1_${_dir}_INCLUDE_DIR})
endforeach()
add_library(dlvins_ros1_bag_storage INTERFACE)
add_library(dlvins::ros1_bag_storage ALIAS dlvins_ros1_bag_storage)
target_include_directories(dlvins_ros1_bag_storage SYSTEM INTERFACE ${_dlvins_ros1_include_dirs}
                           ${roscpp_serialization_INCLUDE_DIRS} ${rostime_INCLUDE_DIRS})
target_link_libraries(dlvins_ros1_bag_storage INTERFACE ${DLVINS_ROSBAG_STORAGE_LIBRARY} ${roscpp_serialization_LIBRARIES}
                      ${rostime_LIBRARIES} ${cpp_common_LIBRARIES} ${roslz4_LIBRARIES} ${DLVINS_CONSOLE_BRIDGE_LIBRARY})

# Our own reader of the format decompresses bz2 chunks with libbz2 (lz4 through the bag module's liblz4).
find_package(BZip2 REQUIRED)
