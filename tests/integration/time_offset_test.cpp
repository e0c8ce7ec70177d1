// Online camera-IMU time offset (td, image stamp + td = IMU time) against simulator truth: the
// simulator stamps images rendered at IMU time t with t - td_true; the estimator must recover
// td_true and, with it, track the ground truth better than without the estimate.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include <fmt/format.h>

#include "dlvins/eval/ate.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/pipeline/runner.h"
#include "dlvins/sim/sequence_writer.h"
#include "support/test_paths.h"

namespace dlvins::pipeline {
namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;

struct Outcome {
  double td_s = 0.0;     ///< final estimate
  double ate_m = 0.0;    ///< SE3 ATE against the simulator's ground truth (IMU clock)
  std::size_t poses = 0;
  std::size_t frames = 0;
  int failures = 0;
};

/// 6 s of EuRoC V1_01's real motion (from 30 s in), simulated in stereo, with its images
/// stamped td_true early. (Its rotations make td well observable; on the hand-held preset's
/// smooth flight the estimate settles 3-6 ms off a 15 ms offset, and a 15 ms offset during its
/// wake-up shake makes the estimator reset, with or without td: see issue 4's report.)
fs::path simulate(const fs::path& dir, double td_true) {
  sim::SimulationOptions so;
  so.motion.profile = (t::sharedDir() / "data/euroc_gt_tum/V1_01_easy.txt").string();
  so.motion.start_s = 30.0;
  so.motion.duration_s = 6.0;
  so.seed = 3;
  so.time_offset_s = td_true;
  const fs::path seq = dir / fmt::format("seq_{}ms", static_cast<int>(std::lround(td_true * 1e3)));
  sim::simulateSequence(seq, so);
  return seq;
}

Outcome run(const fs::path& seq, bool estimate_td) {
  RunOptions o;
  o.sequential = true;                  // also: no solver time cap, the same result on any load
  o.estimator.max_solver_time_s = 0.0;
  o.estimator.estimate_td = estimate_td;
  const RunResult r = runPipeline(seq, o);
  const io::Trajectory gt = io::readTrajectory(seq / "mav0/state_groundtruth_estimate0/data.csv");
  const eval::AteResult ate = eval::computeAte(gt, r.odometry);
  EXPECT_FALSE(ate.failed) << ate.failure_reason;
  return {r.time_offset_s, ate.stats.rmse, r.odometry.size(), r.frames_in, r.failures};
}

void record(const std::string& name, const Outcome& o) {
  ::testing::Test::RecordProperty(name + "_td_ms", fmt::format("{:.3f}", 1e3 * o.td_s));
  ::testing::Test::RecordProperty(name + "_ate_m", fmt::format("{:.5f}", o.ate_m));
}

void expectTracked(const Outcome& o, const std::string& what) {
  EXPECT_EQ(o.failures, 0) << what;
  EXPECT_GE(o.poses, static_cast<std::size_t>(0.9 * static_cast<double>(o.frames))) << what;
}

TEST(TimeOffset, ImagesFifteenMillisecondsLateAreRecoveredAndImproveTheTrajectory) {
  DLVINS_REQUIRE_SHARED();
  const fs::path seq = simulate(t::makeTempDir("td"), 0.015);
  const Outcome fixed = run(seq, false);
  const Outcome estimated = run(seq, true);
  record("fixed", fixed);
  record("estimated", estimated);
  // The mis-modelled baseline (15 ms ignored) may reset once: its b_a swings past 2.5 m/s^2 in the
  // first second (since the gauge factor; it did not before). It must still run through.
  EXPECT_LE(fixed.failures, 1);
  EXPECT_GE(fixed.poses, static_cast<std::size_t>(0.75 * static_cast<double>(fixed.frames)));
  expectTracked(estimated, "td estimated");
  EXPECT_EQ(fixed.td_s, 0.0);
  EXPECT_NEAR(estimated.td_s, 0.015, 0.002);
  EXPECT_LT(estimated.ate_m, 0.5 * fixed.ate_m) << "fixed " << fixed.ate_m << " m, estimated " << estimated.ate_m << " m";
}

TEST(TimeOffset, ImagesTenMillisecondsEarlyAreRecovered) {
  DLVINS_REQUIRE_SHARED();
  const fs::path seq = simulate(t::makeTempDir("td"), -0.010);
  const Outcome estimated = run(seq, true);
  record("estimated", estimated);
  expectTracked(estimated, "td estimated");
  EXPECT_NEAR(estimated.td_s, -0.010, 0.002);
}

TEST(TimeOffset, WithoutAnOffsetTheEstimateStaysAtZeroAndCostsNoAccuracy) {
  DLVINS_REQUIRE_SHARED();
  const fs::path seq = simulate(t::makeTempDir("td"), 0.0);
  const Outcome fixed = run(seq, false);
  const Outcome estimated = run(seq, true);
  record("fixed", fixed);
  record("estimated", estimated);
  expectTracked(estimated, "td estimated");
  EXPECT_NEAR(estimated.td_s, 0.0, 0.002);
  // "Not worse": within 10 % (or half a millimetre) of the run with td fixed at the truth.
  EXPECT_LT(estimated.ate_m, std::max(1.1 * fixed.ate_m, fixed.ate_m + 5e-4))
      << "fixed " << fixed.ate_m << " m, estimated " << estimated.ate_m << " m";
}

}  // namespace
}  // namespace dlvins::pipeline
