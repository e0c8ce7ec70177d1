add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE dlvins::sim benchmark::benchmark dlvins_warnings)

add_executable(frontend_bench frontend_bench.cpp)
target_link_libraries(frontend_bench PRIVATE dlvins::frontend dlvins::io benchmark::benchmark dlvins_warnings)
target_compile_definitions(frontend_bench PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(aliked_bench aliked_bench.cpp)
target_link_libraries(aliked_bench PRIVATE dlvins::dnn dlvins::io benchmark::benchmark dlvins_warnings)
target_compile_definitions(aliked_bench PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(xfeat_bench xfeat_bench.cpp)
target_link_libraries(xfeat_bench PRIVATE dlvins::dnn dlvins::io dlvins_warnings)
target_compile_definitions(xfeat_bench PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(pose_graph_bench pose_graph_bench.cpp)
target_link_libraries(pose_graph_bench PRIVATE dlvins::loop benchmark::benchmark dlvins_warnings)

add_executable(decode_bench decode_bench.cpp)
target_link_libraries(decode_bench PRIVATE dlvins::io opencv_core opencv_imgcodecs dlvins_warnings)
target_compile_definitions(decode_bench PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The allocator the CLI runs with (page faults are expensive here: figures without it mislead).
foreach(b render_bench frontend_bench aliked_bench xfeat_bench pose_graph_bench decode_bench)
  dlvins_use_jemalloc(${b})
endforeach()

add_executable(lightglue_bench lightglue_bench.cpp)
target_link_libraries(lightglue_bench PRIVATE dlvins::dnn dlvins_warnings)
target_compile_definitions(lightglue_bench PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dlvins_use_jemalloc(lightglue_bench)

add_executable(bow_bench bow_bench.cpp)
target_link_libraries(bow_bench PRIVATE dlvins::loop dlvins::sim benchmark::benchmark dlvins_warnings)
target_compile_definitions(bow_bench PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dlvins_use_jemalloc(bow_bench)

add_executable(anyloc_bench anyloc_bench.cpp)
target_link_libraries(anyloc_bench PRIVATE dlvins::loop dlvins::dnn dlvins::io dlvins_warnings)
target_compile_definitions(anyloc_bench PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dlvins_use_jemalloc(anyloc_bench)

add_executable(rosbag2_bench rosbag2_bench.cpp)
target_link_libraries(rosbag2_bench PRIVATE dlvins::bag dlvins_warnings)
target_compile_definitions(rosbag2_bench PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dlvins_use_jemalloc(rosbag2_bench)  # as the CLI runs (glibc's trimming costs a page fault per page of each image)
# ROS 1 bag reading speed and memory (bags of the real clip written by Debian's ROS library).
add_library(dlvins_bench_clip_bag STATIC ${PROJECT_SOURCE_DIR}/tests/support/clip_bag.cpp)
target_include_directories(dlvins_bench_clip_bag PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_include_directories(dlvins_bench_clip_bag SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(dlvins_bench_clip_bag PRIVATE dlvins::ros1_bag_storage opencv_core opencv_imgcodecs)
# Debian's generated ROS 1 message structs need C++17 (std::allocator<void>::rebind).
set_target_properties(dlvins_bench_clip_bag PROPERTIES CXX_STANDARD 17)
add_executable(rosbag1_bench rosbag1_bench.cpp)
target_link_libraries(rosbag1_bench PRIVATE dlvins::bag dlvins_bench_clip_bag dlvins_warnings)
dlvins_use_jemalloc(rosbag1_bench)  # as the CLI runs: glibc would return and re-fault each image buffer
