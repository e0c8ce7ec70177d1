// End to end: simulator -> GFTT/LK -> sliding-window stereo VIO -> evaluation, and the real clip.
#include <algorithm>
#include <fstream>
#include <iostream>
#include <optional>

#include <gtest/gtest.h>

#include "dlvins/camera/camera_yaml.h"
#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/eval/ate.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/image_io.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/pipeline/runner.h"
#include "dlvins/sim/sequence_writer.h"
#include "support/clip_checks.h"
#include "support/test_paths.h"

namespace dlvins::pipeline {
namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;

/// 12 s of the hand-held preset (stereo + IMU) simulated into dir/seq.
void simulateHandheld(const fs::path& dir, std::uint64_t seed) {
  sim::SimulationOptions so;
  so.motion.preset = "handheld";
  so.motion.duration_s = 12.0;
  so.seed = seed;
  sim::simulateSequence(dir / "seq", so);
}

TEST(StereoVio, SimulatedHandheldSequenceWithinHalfAPercentOfThePath) {
  const fs::path dir = t::makeTempDir("vio");
  simulateHandheld(dir, 3);
  // One thread or two: the estimator sees the same events in the same order, so the same poses
  // (without the solver's time cap, which a sequential run drops as well).
  RunOptions threaded;
  threaded.estimator.max_solver_time_s = 0.0;
  const RunResult r = runPipeline(dir / "seq", threaded);
  writeRunOutputs(r, dir / "out");
  RunOptions sequential;
  sequential.sequential = true;
  const RunResult s = runPipeline(dir / "seq", sequential);
  ASSERT_EQ(s.odometry.size(), r.odometry.size());
  for (std::size_t k = 0; k < s.odometry.size(); ++k) {
    EXPECT_EQ(s.odometry.stamps[k], r.odometry.stamps[k]);
    EXPECT_EQ(s.odometry.poses[k].translation(), r.odometry.poses[k].translation()) << k;
  }
  EXPECT_EQ(r.failures, 0);
  EXPECT_GE(r.odometry.size(), static_cast<std::size_t>(0.9 * static_cast<double>(r.frames_in)));
  const io::Trajectory gt = io::readTrajectory(dir / "seq/mav0/state_groundtruth_estimate0/data.csv");
  const io::Trajectory est = io::readTrajectory(dir / "out/odometry.tum");
  const eval::AteResult ate = eval::computeAte(gt, est);
  EXPECT_FALSE(ate.failed) << ate.failure_reason;
  EXPECT_LT(ate.stats.rmse, 0.005 * ate.gt_length_m) << "rmse " << ate.stats.rmse << " path " << ate.gt_length_m;
  ::testing::Test::RecordProperty("ate_rmse_m", std::to_string(ate.stats.rmse));
  ::testing::Test::RecordProperty("path_m", std::to_string(ate.gt_length_m));
}

// VINS-Fusion's default: the front-end tracks every frame, the estimator takes every second one.
TEST(StereoVio, EstimatingEverySecondFrameStillTracksAllAndStaysWithinHalfAPercent) {
  const fs::path dir = t::makeTempDir("vio_every2");
  simulateHandheld(dir, 4);
  RunOptions o;
  o.sequential = true;
  o.estimate_every = 2;
  const RunResult r = runPipeline(dir / "seq", o);
  writeRunOutputs(r, dir / "out");
  ASSERT_EQ(r.frames.size(), r.frames_in);
  std::size_t estimated = 0;
  for (std::size_t k = 0; k < r.frames.size(); ++k) {
    EXPECT_EQ(r.frames[k].estimated, k % 2 == 0) << k;
    EXPECT_GT(r.frames[k].features_cam0, 0u) << "every frame is tracked";
    estimated += r.frames[k].estimated;
  }
  EXPECT_EQ(r.failures, 0);
  EXPECT_LE(r.odometry.size(), estimated);
  EXPECT_GE(r.odometry.size(), static_cast<std::size_t>(0.9 * static_cast<double>(estimated)));
  const io::Trajectory gt = io::readTrajectory(dir / "seq/mav0/state_groundtruth_estimate0/data.csv");
  const eval::AteResult ate = eval::computeAte(gt, io::readTrajectory(dir / "out/odometry.tum"));
  EXPECT_FALSE(ate.failed) << ate.failure_reason;
  EXPECT_LT(ate.stats.rmse, 0.005 * ate.gt_length_m) << "rmse " << ate.stats.rmse << " path " << ate.gt_length_m;
  ::testing::Test::RecordProperty("ate_rmse_m", std::to_string(ate.stats.rmse));
  o.estimate_every = 0;
  EXPECT_THROW(runPipeline(dir / "seq", o), InputError);
}

TEST(StereoVio, OnlineExtrinsicsRecoverAPerturbedCalibration) {
  // The estimator starts from a cam1 calibration off by 1 cm and 0.5 deg and recovers it.
  const fs::path dir = t::makeTempDir("vio");
  simulateHandheld(dir, 5);
  const auto yaml = dir / "seq/mav0/cam1/sensor.yaml";
  camera::CameraCalibration cam1 = camera::loadCameraYaml(yaml);
  const SE3 truth = cam1.T_B_C;
  cam1.T_B_C = truth * SE3(so3::expQuat(Eigen::Vector3d(0.0, 0.5 * M_PI / 180.0, 0.0)), Eigen::Vector3d(0.01, 0, 0));
  camera::saveEurocSensorYaml(cam1, yaml);
  RunOptions o;
  o.estimator.estimate_extrinsics = true;
  o.estimator.max_solver_time_s = 0.0;  // a capped solve depends on the machine's load
  const RunResult r = runPipeline(dir / "seq", o);
  ASSERT_EQ(r.extrinsics.size(), 2u);
  const SE3 err = truth.inverse() * r.extrinsics[1];
  ::testing::Test::RecordProperty("translation_error_m", std::to_string(err.translation().norm()));
  ::testing::Test::RecordProperty("rotation_error_deg", std::to_string(so3::angle(err.quaternion()) * 180.0 / M_PI));
  EXPECT_LT(err.translation().norm(), 0.005) << "started 10 mm off";
  EXPECT_LT(so3::angle(err.quaternion()) * 180.0 / M_PI, 0.2) << "started 0.5 deg off";
  EXPECT_EQ(r.failures, 0);
}

TEST(StereoVio, StandingStillAfterAFlightDoesNotDrift) {
  DLVINS_REQUIRE_SHARED();
  // KAIST VIO "circle" from 20 s: a hop of the drone, then 10 s on the ground. Without parallax
  // no keyframe is made; before max_keyframe_interval_s the dropped frames' IMU intervals merged
  // into one preintegration of many seconds, which dragged the whole window by 3-6 cm.
  const fs::path dir = t::makeTempDir("vio");
  sim::SimulationOptions so;
  so.motion.profile = (t::sharedDir() / "data/motion_profiles/kaist_vio/circle.txt").string();
  so.motion.start_s = 20.0;
  so.motion.duration_s = 18.0;
  so.seed = 2;
  sim::simulateSequence(dir / "seq", so);
  const io::Trajectory gt = io::readTrajectory(dir / "seq/mav0/state_groundtruth_estimate0/data.csv");
  // The static phase: from the last true pose more than 3 mm from the final one.
  const Eigen::Vector3d rest = gt.poses.back().translation();
  Timestamp still_from = gt.stamps.front();
  for (std::size_t k = 0; k < gt.size(); ++k)
    if ((gt.poses[k].translation() - rest).norm() > 0.003) still_from = gt.stamps[k];
  ASSERT_GE(toSeconds(gt.stamps.back() - still_from), 8.0) << "the profile should end with a long standstill";
  RunOptions o;
  o.sequential = true;
  const RunResult r = runPipeline(dir / "seq", o);
  EXPECT_EQ(r.failures, 0);
  double drift = 0.0;
  std::optional<Eigen::Vector3d> first;
  int still = 0;
  for (std::size_t k = 0; k < r.odometry.size(); ++k) {
    if (r.odometry.stamps[k] < still_from + fromSeconds(0.5)) continue;
    const Eigen::Vector3d p = r.odometry.poses[k].translation();
    if (!first) first = p;
    drift = std::max(drift, (p - *first).norm());
    ++still;
  }
  EXPECT_GE(still, 150);
  ::testing::Test::RecordProperty("static_drift_m", std::to_string(drift));
  EXPECT_LT(drift, 0.01) << "estimated motion while the true body stands still";
}

TEST(StereoVio, RealEurocClipRunsAndTracksTheGroundTruth) {
  DLVINS_REQUIRE_SHARED();
  // Measured 0.0052 m; VINS-Fusion reaches 0.0062 m, OpenVINS 0.0052 m (issue 4's table).
  const RunOptions defaults;
  t::expectClipTracked(defaults, 0.01);
}

TEST(StereoVio, UnknownFrontEndOrModeIsAnError) {
  RunOptions o;
  o.frontend = "orb_lk";
  EXPECT_THROW(runPipeline("/nonexistent", o), InputError);
  o.frontend = "gftt";
  EXPECT_THROW(runPipeline("/nonexistent", o), InputError);
  RunOptions trinocular;
  trinocular.mode = "trinocular";
  o = trinocular;
  EXPECT_THROW(runPipeline("/nonexistent", o), InputError);
}

/// Largest angle between the estimated and the true gravity direction in the body frame over the
/// first `seconds` of estimates (roll and pitch errors; yaw is unobservable) [deg].
double gravityDirectionErrorDeg(const io::Trajectory& gt, const io::Trajectory& est, double seconds) {
  double worst = 0.0;
  std::size_t g = 0;
  for (std::size_t k = 0; k < est.size() && est.stamps[k] - est.stamps[0] <= static_cast<Timestamp>(seconds * 1e9); ++k) {
    while (g + 1 < gt.size() && gt.stamps[g + 1] <= est.stamps[k]) ++g;
    const Eigen::Vector3d up_est = est.poses[k].rotation().transpose() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d up_gt = gt.poses[g].rotation().transpose() * Eigen::Vector3d::UnitZ();
    worst = std::max(worst, std::acos(std::clamp(up_est.dot(up_gt), -1.0, 1.0)) * 180.0 / M_PI);
  }
  return worst;
}

TEST(MonoVio, SimulatedHandheldInitializesWithScaleAndGravityThenStaysWithinOnePercent) {
  const fs::path dir = t::makeTempDir("vio");
  simulateHandheld(dir, 3);
  const RunResult r = runPipeline(dir / "seq", t::shippedOptions("gftt_lk", "mono"));
  EXPECT_EQ(r.failures, 0) << (r.reset_reasons.empty() ? "" : r.reset_reasons.front());
  ASSERT_GE(r.odometry.size(), static_cast<std::size_t>(0.8 * static_cast<double>(r.frames_in)));
  const io::Trajectory gt = io::readTrajectory(dir / "seq/mav0/state_groundtruth_estimate0/data.csv");
  // Initialization: over the first second of estimates, the scale (of a 7-DoF alignment) is
  // within 5 % and gravity within 1 degree (issue 4's targets).
  io::Trajectory first_second;
  for (std::size_t k = 0; k < r.odometry.size() && r.odometry.stamps[k] - r.odometry.stamps[0] <= 1'000'000'000; ++k) {
    first_second.stamps.push_back(r.odometry.stamps[k]);
    first_second.poses.push_back(r.odometry.poses[k]);
  }
  eval::AteOptions sim3;
  sim3.align = eval::AlignMode::Sim3;
  const eval::AteResult early = eval::computeAte(gt, first_second, sim3);
  ASSERT_FALSE(early.failed) << early.failure_reason;
  EXPECT_NEAR(early.scale, 1.0, 0.05);
  const double gravity_deg = gravityDirectionErrorDeg(gt, r.odometry, 1.0);
  EXPECT_LT(gravity_deg, 1.0);
  const eval::AteResult ate = eval::computeAte(gt, r.odometry);
  EXPECT_FALSE(ate.failed) << ate.failure_reason;
  EXPECT_LT(ate.stats.rmse, 0.01 * ate.gt_length_m) << "rmse " << ate.stats.rmse << " path " << ate.gt_length_m;
  ::testing::Test::RecordProperty("init_scale_error", std::to_string(std::abs(early.scale - 1.0)));
  ::testing::Test::RecordProperty("init_gravity_error_deg", std::to_string(gravity_deg));
  ::testing::Test::RecordProperty("ate_rmse_m", std::to_string(ate.stats.rmse));
}

// A corrupt image mid-sequence: the run stops with an InputError naming the file, whether the
// images are decoded by the front-end, by the decode-ahead thread, or on one thread.
TEST(StereoVio, ACorruptImageIsASkipOrAnErrorNamingItsFileOnEveryThreadLayout) {
  const fs::path dir = t::makeTempDir("vio_corrupt");
  sim::SimulationOptions so;
  so.motion.preset = "handheld";
  so.motion.duration_s = 2.0;
  so.seed = 5;
  sim::simulateSequence(dir / "seq", so);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir / "seq/mav0/cam1/data")) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GT(files.size(), 20u);
  const fs::path bad = files[20];
  std::ofstream(bad, std::ios::binary | std::ios::trunc) << "not a png";
  for (const auto& [sequential, decode_ahead] : {std::pair{false, 4}, std::pair{false, 0}, std::pair{true, 4}}) {
    // With no skips allowed: an error naming the file.
    RunOptions o;
    o.sequential = sequential;
    o.decode_ahead = decode_ahead;
    o.max_bad_frames = 0;
    try {
      runPipeline(dir / "seq", o);
      ADD_FAILURE() << "no error (sequential " << sequential << ", decode_ahead " << decode_ahead << ")";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(bad.filename().string()), std::string::npos) << e.what();
    }
    // By default: that frame skipped, counted and named; the run goes on.
    o.max_bad_frames = 3;
    const RunResult r = runPipeline(dir / "seq", o);
    ASSERT_EQ(r.bad_frames.size(), 1u) << "sequential " << sequential << ", decode_ahead " << decode_ahead;
    EXPECT_NE(r.bad_frames[0].find(bad.filename().string()), std::string::npos) << r.bad_frames[0];
    EXPECT_FALSE(r.odometry.empty());
  }
  RunOptions negative;
  negative.decode_ahead = -1;
  EXPECT_THROW(runPipeline(dir / "seq", negative), InputError);
}

TEST(StereoVio, LosingTheImagesResetsAndReinitializes) {
  // Half a second of black frames in the middle: no tracks, so the estimator must notice, reset
  // and initialize again once images return, never crash or keep a drifting state.
  const fs::path dir = t::makeTempDir("vio");
  simulateHandheld(dir, 4);
  Image8U black;
  black.width = 752;
  black.height = 480;
  black.pixels.assign(752 * 480, 0);
  int blanked = 0;
  for (const char* cam : {"cam0", "cam1"})
    for (const auto& e : fs::directory_iterator(dir / "seq/mav0" / cam / "data")) {
      const Timestamp stamp = std::stoll(e.path().stem().string());
      const Timestamp rel = stamp - 1'500'000'000'000'000'000;  // the simulator's first stamp
      if (rel >= 6'000'000'000 && rel < 6'500'000'000) {
        io::writePng(black, e.path());
        ++blanked;
      }
    }
  ASSERT_EQ(blanked, 20);
  RunOptions o;
  o.estimator.max_solver_time_s = 0.0;  // a capped solve depends on the machine's load
  const RunResult r = runPipeline(dir / "seq", o);
  ASSERT_GE(r.failures, 1);
  EXPECT_NE(r.reset_reasons.front().find("too few tracked landmarks"), std::string::npos) << r.reset_reasons.front();
  // Estimates before the gap and again after it.
  std::size_t before = 0, after = 0;
  for (const Timestamp t_ns : r.odometry.stamps) {
    const Timestamp rel = t_ns - 1'500'000'000'000'000'000;
    before += rel < 6'000'000'000;
    after += rel > 8'000'000'000;
  }
  EXPECT_GT(before, 80u);
  EXPECT_GT(after, 60u) << "re-initialized within 1.5 s of the images' return";
  // The estimates after the reset continue the trajectory (IMU dead reckoning bridges the gap), so
  // one alignment fits the whole run. Measured 0.013 m; restarting at a new origin and yaw, as
  // before, gave 0.26 m.
  const io::Trajectory gt = io::readTrajectory(dir / "seq/mav0/state_groundtruth_estimate0/data.csv");
  const eval::AteResult ate = eval::computeAte(gt, r.odometry);
  ASSERT_FALSE(ate.failed) << ate.failure_reason;
  std::cout << "ATE over the reset: " << ate.stats.rmse << " m of a " << ate.gt_length_m << " m path\n";
  EXPECT_LT(ate.stats.rmse, 0.01 * ate.gt_length_m);
  writeRunOutputs(r, dir / "out");
  EXPECT_TRUE(fs::exists(dir / "out/estimator_metrics.csv"));
}

TEST(MonoVio, RealEurocClipRunsAndTracksTheGroundTruth) {
  DLVINS_REQUIRE_SHARED();
  // Measured 0.0064 m; VINS-Fusion mono reaches 0.0063 m here (issue 4's table).
  t::expectClipTracked(t::shippedOptions("gftt_lk", "mono"), 0.012);
}

}  // namespace
}  // namespace dlvins::pipeline
