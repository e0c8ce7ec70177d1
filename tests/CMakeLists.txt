add_library(dlvins_test_support STATIC support/test_paths.cpp)
target_include_directories(dlvins_test_support PUBLIC ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(dlvins_test_support PUBLIC DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(dlvins_test_support PUBLIC GTest::gtest)

# Whole pipelines and full-resolution networks allocate large buffers per frame: they link the
# caching allocator with the CLI's settings (dlvins_use_jemalloc, cmake/dlvins_helpers.cmake).

dlvins_test(core_test
  SOURCES unit/core/timestamp_test.cpp unit/core/lie_test.cpp unit/core/timing_test.cpp
  DEPS dlvins::core)

dlvins_test(camera_test
  SOURCES unit/camera/camera_model_test.cpp unit/camera/camera_yaml_test.cpp
  DEPS dlvins::camera opencv_core opencv_calib3d opencv_ccalib)
target_include_directories(camera_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

find_package(ZLIB REQUIRED)  # the PNG decoder's test inflates rows itself to see their filters
dlvins_test(io_test
  SOURCES unit/io/trajectory_io_test.cpp unit/io/euroc_reader_test.cpp unit/io/png_decoder_test.cpp
  DEPS dlvins::io opencv_core opencv_imgcodecs ZLIB::ZLIB)

dlvins_test(bag_test
  SOURCES unit/io/bag_source_test.cpp unit/io/ros_messages_test.cpp
  DEPS dlvins::bag dlvins::io)
# roscpp's own serializer, the independent truth for ROS 1 bytes: ROS 1's generated message
# headers need C++17, so it is a library of its own, compiled as C++17.
add_library(dlvins_ros1_reference STATIC support/ros1_reference.cpp)
target_include_directories(dlvins_ros1_reference PUBLIC ${PROJECT_SOURCE_DIR}/tests)
set_target_properties(dlvins_ros1_reference PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_link_libraries(dlvins_ros1_reference PUBLIC dlvins::ros1_bag_storage)
target_link_libraries(bag_test PRIVATE dlvins_ros1_reference)

# configs/datasets/*: compose, calibration folders, camera round trips, masks, the reference files'
# numbers (../shared/data/calibration); fast.
dlvins_test(dataset_configs_test
  SOURCES unit/io/dataset_configs_test.cpp
  DEPS dlvins::pipeline dlvins::io yaml-cpp)

dlvins_test(rosbag2_test
  SOURCES unit/io/rosbag2_test.cpp
  DEPS dlvins::bag yaml-cpp fmt::fmt)

# ROS 1 bags of the real clip written by Debian's ROS library itself (the reference for bag tests).
add_library(dlvins_clip_bag STATIC support/clip_bag.cpp)
target_link_libraries(dlvins_clip_bag PUBLIC dlvins_test_support dlvins::ros1_bag_storage opencv_core opencv_imgcodecs)
target_include_directories(dlvins_clip_bag SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
# Debian's generated ROS 1 message structs (sensor_msgs::Image, ...) use std::allocator<void>::rebind,
# which C++20 removed: the code that instantiates them is compiled as C++17.
set_target_properties(dlvins_clip_bag PROPERTIES CXX_STANDARD 17)

dlvins_test(rosbag1_test
  SOURCES unit/io/rosbag1_test.cpp
  DEPS dlvins::bag dlvins_clip_bag)
set_target_properties(rosbag1_test PROPERTIES CXX_STANDARD 17)

dlvins_test(eval_test
  SOURCES unit/eval/alignment_test.cpp unit/eval/ate_test.cpp unit/eval/evo_reference_test.cpp
          unit/eval/rpe_test.cpp
  DEPS dlvins::eval nlohmann_json::nlohmann_json)

find_package(SQLite3 REQUIRED)  # the bench tests read results databases directly
dlvins_test(bench_test
  SOURCES unit/bench/sweep_spec_test.cpp unit/bench/report_test.cpp
  DEPS dlvins::bench SQLite::SQLite3 nlohmann_json::nlohmann_json)

dlvins_test(sweep_cli_test
  SOURCES integration/sweep_cli_test.cpp support/slurm_cluster.cpp
  DEPS dlvins::bench dlvins::io SQLite::SQLite3 nlohmann_json::nlohmann_json)
add_dependencies(sweep_cli_test dlvins)
target_compile_definitions(sweep_cli_test PRIVATE DLVINS_BINARY_PATH="$<TARGET_FILE:dlvins>")

dlvins_test(cli_test
  SOURCES integration/cli_test.cpp
  DEPS dlvins::io nlohmann_json::nlohmann_json)
add_dependencies(cli_test dlvins)
target_compile_definitions(cli_test PRIVATE DLVINS_BINARY_PATH="$<TARGET_FILE:dlvins>")

dlvins_test(bag_cli_test
  SOURCES integration/bag_cli_test.cpp
  DEPS dlvins::bag dlvins::io dlvins_clip_bag nlohmann_json::nlohmann_json)
add_dependencies(bag_cli_test dlvins)
target_compile_definitions(bag_cli_test PRIVATE DLVINS_BINARY_PATH="$<TARGET_FILE:dlvins>")

dlvins_test(vocab_cli_test
  SOURCES integration/vocab_cli_test.cpp
  DEPS dlvins::loop dlvins::sim dlvins::io)
add_dependencies(vocab_cli_test dlvins default_vocabulary)
target_compile_definitions(vocab_cli_test PRIVATE DLVINS_BINARY_PATH="$<TARGET_FILE:dlvins>"
                                                  DLVINS_BINARY_DIR="${PROJECT_BINARY_DIR}")

dlvins_test(sim_motion_test
  SOURCES unit/sim/motion_test.cpp
  DEPS dlvins::sim)

dlvins_test(sim_sequence_test
  SOURCES integration/simulate_test.cpp
  DEPS dlvins::sim dlvins::io)

dlvins_test(imu_test
  SOURCES unit/imu/preintegration_test.cpp
  DEPS dlvins::imu dlvins::sim)

add_library(dlvins_factor_checks STATIC support/factor_checks.cpp)
target_link_libraries(dlvins_factor_checks PUBLIC dlvins_test_support dlvins::estimator GTest::gtest)

dlvins_test(estimator_test
  SOURCES unit/estimator/imu_factor_test.cpp unit/estimator/projection_factor_test.cpp
          unit/estimator/marginalization_test.cpp unit/estimator/feature_manager_test.cpp
          unit/estimator/gauge_factor_test.cpp unit/estimator/estimator_events_test.cpp
  DEPS dlvins::estimator dlvins::sim dlvins::eval dlvins_factor_checks)

# Bounded memory (issue 21): the estimator's heap and containers over an 800-frame feature-level
# simulation (about 30 s here); glibc's allocator, whose mallinfo2 counts the bytes in use.
dlvins_test(estimator_memory_test
  SOURCES unit/estimator/estimator_memory_test.cpp support/feature_sim.cpp
  DEPS dlvins::estimator dlvins::sim)

# Covariance weighting (issue 20): propagation through every camera model, whitened factors, and
# the ablation on a feature-level simulation with known anisotropic keypoint noise.
dlvins_test(covariance_weighting_test
  SOURCES unit/estimator/covariance_weighting_test.cpp support/feature_sim.cpp
  DEPS dlvins::estimator dlvins::sim dlvins::eval dlvins_factor_checks)

dlvins_test(frontend_test
  SOURCES unit/frontend/lk_tracker_test.cpp unit/frontend/sift_extractor_test.cpp
          unit/frontend/magsac_verifier_test.cpp unit/frontend/stereo_gate_test.cpp
          unit/frontend/matching_tracker_test.cpp
  DEPS dlvins::frontend dlvins::io dlvins::sim dlvins_euroc_stereo)

dlvins_test(loop_bow_test
  SOURCES unit/loop/bow_test.cpp
  DEPS dlvins::loop dlvins::sim)

dlvins_test(sim_render_test
  SOURCES unit/sim/renderer_test.cpp unit/sim/world_test.cpp
  DEPS dlvins::sim)

dlvins_test(init_test
  SOURCES unit/init/visual_inertial_alignment_test.cpp unit/init/mono_sfm_test.cpp
  DEPS dlvins::init dlvins::sim)

dlvins_test(loop_pose_graph_test
  SOURCES unit/loop/pose_graph_test.cpp
  DEPS dlvins::loop dlvins_factor_checks)

add_library(dlvins_euroc_stereo STATIC support/euroc_stereo.cpp)
target_link_libraries(dlvins_euroc_stereo PUBLIC dlvins_test_support dlvins::camera)

add_library(dlvins_clip_checks STATIC support/clip_checks.cpp)
target_link_libraries(dlvins_clip_checks PUBLIC dlvins_test_support dlvins::pipeline dlvins::eval GTest::gtest)

dlvins_test(vio_test
  SOURCES integration/vio_test.cpp
  DEPS dlvins::pipeline dlvins::sim dlvins::eval dlvins_clip_checks)
dlvins_use_jemalloc(vio_test)

# Faults in the data (issue 21) injected into copies of the real clip, and the IMU guard.
dlvins_test(data_fault_test
  SOURCES integration/data_fault_test.cpp unit/pipeline/data_faults_test.cpp
  DEPS dlvins::pipeline dlvins::io dlvins::eval nlohmann_json::nlohmann_json)
dlvins_use_jemalloc(data_fault_test)
add_dependencies(data_fault_test dlvins)
target_compile_definitions(data_fault_test PRIVATE DLVINS_BINARY_PATH="$<TARGET_FILE:dlvins>")

dlvins_test(pipeline_parts_test
  SOURCES integration/pipeline_parts_test.cpp
  DEPS dlvins::pipeline dlvins::sim dlvins::eval)
dlvins_use_jemalloc(pipeline_parts_test)

dlvins_test(loop_verification_test
  SOURCES unit/loop/verification_test.cpp
  DEPS dlvins::loop)

# Loop closure end to end on simulated sequences that revisit (and do not revisit) places.
dlvins_test(loop_closure_test
  SOURCES integration/loop_closure_test.cpp
  DEPS dlvins::pipeline dlvins::sim dlvins::eval dlvins::dnn)
dlvins_use_jemalloc(loop_closure_test)
add_dependencies(loop_closure_test default_vocabulary)

dlvins_test(time_offset_test
  SOURCES integration/time_offset_test.cpp
  DEPS dlvins::pipeline dlvins::sim dlvins::eval)
dlvins_use_jemalloc(time_offset_test)

dlvins_test(learned_vio_test
  SOURCES integration/learned_vio_test.cpp
  DEPS dlvins::pipeline dlvins::eval dlvins_clip_checks)
dlvins_use_jemalloc(learned_vio_test)

dlvins_test(config_test
  SOURCES unit/config/option_registry_test.cpp
  DEPS dlvins::config dlvins::pipeline)

dlvins_test(dnn_superpoint_test
  SOURCES unit/dnn/superpoint_test.cpp
  DEPS dlvins::dnn dlvins::io)
dlvins_use_jemalloc(dnn_superpoint_test)

dlvins_test(dnn_onednn_test
  SOURCES unit/dnn/onednn_convnet_test.cpp
  DEPS dlvins::dnn)

dlvins_test(dnn_aliked_test
  SOURCES unit/dnn/aliked_test.cpp unit/dnn/raco_test.cpp unit/dnn/learned_extractors_test.cpp
  DEPS dlvins::dnn dlvins::camera dlvins::io dlvins_euroc_stereo)
dlvins_use_jemalloc(dnn_aliked_test)

dlvins_test(dnn_test
  SOURCES unit/dnn/checkpoint_test.cpp unit/dnn/xfeat_test.cpp unit/dnn/xfeat_stem_test.cpp
  DEPS dlvins::dnn dlvins::io dlvins::camera dlvins_euroc_stereo opencv_core opencv_calib3d)
dlvins_use_jemalloc(dnn_test)

dlvins_test(dnn_dinov2_test
  SOURCES unit/dnn/dinov2_test.cpp
  DEPS dlvins::dnn)
dlvins_use_jemalloc(dnn_dinov2_test)

dlvins_test(loop_vlad_test
  SOURCES unit/loop/vlad_test.cpp
  DEPS dlvins::loop dlvins::dnn dlvins::io)

dlvins_test(dnn_lightglue_test
  SOURCES unit/dnn/lightglue_test.cpp unit/dnn/onnx_reader_test.cpp
  DEPS dlvins::dnn dlvins::io dlvins::camera dlvins_euroc_stereo)
dlvins_use_jemalloc(dnn_lightglue_test)

# The Slurm engine of `dlvins bench sweep`: its pieces without a cluster, then a sparse array job on
# a one-node cluster the test starts itself (support/slurm_cluster; skipped where it cannot start).
dlvins_test(bench_slurm_test
  SOURCES unit/bench/slurm_job_test.cpp unit/bench/slurm_engine_test.cpp support/slurm_cluster.cpp
  DEPS dlvins::bench dlvins::config)
