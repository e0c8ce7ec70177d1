dlvins_module(core
  SOURCES core/error.cpp core/timestamp.cpp core/so3.cpp core/se3.cpp core/timing.cpp core/image.cpp core/atomic_write.cpp
  DEPS Eigen3::Eigen fmt::fmt)

dlvins_module(config
  SOURCES config/yaml_file.cpp config/option_registry.cpp
  DEPS dlvins::core yaml-cpp)

dlvins_module(camera
  SOURCES camera/camera_model.cpp camera/pinhole_radtan.cpp camera/equidistant.cpp camera/mei.cpp
          camera/camera_yaml.cpp
  DEPS dlvins::core dlvins::config)

dlvins_module(io
  SOURCES io/text_table.cpp io/trajectory.cpp io/trajectory_io.cpp io/image_io.cpp io/png_decoder.cpp
          io/source.cpp io/calibration_folder.cpp io/euroc/euroc_reader.cpp
  DEPS dlvins::core dlvins::config dlvins::camera opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(dlvins_io SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
# 8-bit grey PNGs (every VIO data set's) inflate through libdeflate (io/png_decoder.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(DLVINS_DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
target_link_libraries(dlvins_io PRIVATE PkgConfig::DLVINS_DEFLATE)

# ROS bags without ROS (io/bag/): the common layer, then one line per container.
dlvins_module(bag
  SOURCES io/bag/bag_reader.cpp io/bag/ros_messages.cpp io/bag/bag_source.cpp
          io/bag/bag_convert.cpp io/bag/decompress.cpp
          io/bag/rosbag1/rosbag1_format.cpp io/bag/rosbag1/rosbag1_reader.cpp io/bag/rosbag1/rosbag1_writer.cpp
          io/bag/rosbag2.cpp io/bag/rosbag2/metadata.cpp io/bag/rosbag2/sqlite_storage.cpp
          io/bag/rosbag2/mcap_reader.cpp io/bag/rosbag2/mcap_writer.cpp
  DEPS dlvins::core dlvins::config dlvins::camera dlvins::io opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(dlvins_bag SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
# rosbag2's storage files: sqlite3 (.db3) and MCAP with zstd / lz4 chunks (CRCs through zlib).
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
pkg_check_modules(DLVINS_ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(DLVINS_LZ4 REQUIRED IMPORTED_TARGET liblz4)
target_link_libraries(dlvins_bag PRIVATE SQLite::SQLite3 ZLIB::ZLIB PkgConfig::DLVINS_ZSTD PkgConfig::DLVINS_LZ4
                                         spdlog::spdlog)
# ROS 1 bags: our reader (bz2 chunks through libbz2, lz4 through liblz4 above), Debian's ROS 1
# bag library for writing (cmake/dlvins_ros1.cmake).
target_link_libraries(dlvins_bag PRIVATE dlvins::ros1_bag_storage BZip2::BZip2)

dlvins_module(eval
  SOURCES eval/association.cpp eval/alignment.cpp eval/stats.cpp eval/ate.cpp eval/rpe.cpp eval/synthetic_trajectory.cpp
  DEPS dlvins::core dlvins::io)

dlvins_module(imu
  SOURCES imu/preintegration.cpp
  DEPS dlvins::core)

dlvins_module(frontend
  SOURCES frontend/frontend_registry.cpp frontend/extract/gftt_extractor.cpp frontend/extract/sift_extractor.cpp
          frontend/track_book.cpp frontend/track/lk_tracker.cpp frontend/verify/fm_ransac.cpp
          frontend/verify/magsac.cpp frontend/verify/stereo_gate.cpp frontend/matcher_registry.cpp
          frontend/match/nn_matcher.cpp frontend/track/matching_tracker.cpp
  DEPS dlvins::core dlvins::config dlvins::camera opencv_core opencv_imgproc opencv_video opencv_calib3d
       opencv_features2d)
target_include_directories(dlvins_frontend SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

dlvins_module(estimator
  SOURCES estimator/pose_manifold.cpp estimator/factors/imu_factor.cpp estimator/factors/projection_factor.cpp estimator/factors/projection_core.cpp estimator/factors/bias_prior_factor.cpp estimator/factors/gauge_factor.cpp
          estimator/marginalization/marginalization.cpp estimator/feature_manager.cpp
          estimator/estimator.cpp estimator/estimator_solve.cpp estimator/estimator_options.cpp
          estimator/estimator_events.cpp estimator/estimator_failure.cpp
          estimator/covariance_weighting.cpp estimator/online_gain.cpp
  DEPS dlvins::core dlvins::config dlvins::imu dlvins::init dlvins::frontend dlvins::camera Ceres::ceres)

dlvins_module(init
  SOURCES init/visual_inertial_alignment.cpp init/mono_sfm.cpp
  DEPS dlvins::core dlvins::imu Ceres::ceres opencv_core opencv_calib3d)
target_include_directories(dlvins_init SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

dlvins_module(sim
  SOURCES sim/texture.cpp sim/world.cpp sim/box_world.cpp sim/renderer.cpp
          sim/bspline_se3.cpp sim/motion_profile.cpp sim/imu_synthesizer.cpp sim/sequence_writer.cpp
  DEPS dlvins::core dlvins::camera dlvins::io Threads::Threads)

# The only module that includes torch. Its public headers (used by frontend adapters, the CLI) are
# torch-free; torch headers are included as SYSTEM so our warnings do not apply to them.
dlvins_module(dnn
  SOURCES dnn/checkpoint.cpp dnn/sha256.cpp dnn/preprocess.cpp dnn/learned_extractor.cpp dnn/xfeat.cpp
          dnn/model_catalog.cpp dnn/learned_extractors.cpp dnn/superpoint.cpp dnn/aliked_ops.cpp dnn/aliked.cpp
          dnn/raco.cpp dnn/network_adapters.cpp dnn/onednn_convnet.cpp dnn/xfeat_stem.cpp dnn/vector_clones.cpp
          dnn/gemm.cpp dnn/onnx_reader.cpp dnn/lightglue.cpp dnn/lightglue_onnx.cpp dnn/lightglue_matcher.cpp
          dnn/dinov2.cpp
  DEPS dlvins::core dlvins::frontend ${TORCH_LIBRARIES})
if(dnnl_FOUND)
  target_link_libraries(dlvins_dnn PRIVATE DNNL::dnnl)
  target_compile_definitions(dlvins_dnn PRIVATE DLVINS_WITH_ONEDNN=1)
endif()
if(OpenMP_CXX_FOUND)
  target_link_libraries(dlvins_dnn PRIVATE OpenMP::OpenMP_CXX)
endif()
target_compile_definitions(dlvins_dnn PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                              DLVINS_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_include_directories(dlvins_dnn SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})

dlvins_module(loop
  SOURCES loop/loop_closer.cpp loop/pose_graph/four_dof_factor.cpp loop/pose_graph/four_dof_init.cpp
          loop/pose_graph/pose_graph.cpp loop/bow/brief_extractor.cpp loop/bow/vocabulary.cpp
          loop/bow/vocabulary_train.cpp loop/bow/vocabulary_io.cpp loop/bow/bow_database.cpp
          loop/vlad/vlad.cpp loop/vlad/vlad_training.cpp
          loop/verification.cpp loop/visual_loop_closer.cpp loop/bow_recognizer.cpp loop/vlad_recognizer.cpp
  DEPS dlvins::core dlvins::config dlvins::io dlvins::estimator dlvins::camera dlvins::dnn opencv_core opencv_imgproc
       opencv_calib3d)

dlvins_module(pipeline
  SOURCES pipeline/runner.cpp pipeline/estimator_stage.cpp pipeline/data_faults.cpp pipeline/frame_log_writer.cpp
  DEPS dlvins::loop dlvins::io dlvins::bag dlvins::config dlvins::frontend dlvins::estimator dlvins::dnn nlohmann_json::nlohmann_json)

# Sweeps over front-ends x datasets x modes: runs as child processes, results in SQLite, tables.
dlvins_module(bench
  SOURCES bench/sweep_spec.cpp bench/process.cpp bench/run_task.cpp bench/result_store.cpp bench/sweep_runner.cpp
          bench/report.cpp bench/sweep_plots.cpp bench/capture_command.cpp bench/slurm_job.cpp bench/slurm_engine.cpp
  DEPS dlvins::pipeline dlvins::eval dlvins::io dlvins::bag dlvins::config dlvins::frontend dlvins::loop
       nlohmann_json::nlohmann_json)
target_link_libraries(dlvins_bench PRIVATE SQLite::SQLite3 spdlog::spdlog fmt::fmt)
target_compile_definitions(dlvins_bench PRIVATE DLVINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

