#include "dlvins/eval/rpe.h"

#include <numbers>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/eval/synthetic_trajectory.h"

namespace dlvins::eval {
namespace {

io::Trajectory straightLine(std::size_t n, double step_m) {
  io::Trajectory t;
  for (std::size_t i = 0; i < n; ++i) {
    t.stamps.push_back(static_cast<Timestamp>(i) * 100'000'000LL + kNsPerSecond);
    t.poses.emplace_back(Eigen::Quaterniond::Identity(), Eigen::Vector3d(step_m * static_cast<double>(i), 0, 0));
  }
  return t;
}

TEST(RpePairs, FramesConsecutiveAndAllPairs) {
  const io::Trajectory t = straightLine(10, 1.0);
  RpeOptions o;
  o.delta = 3;
  EXPECT_EQ(rpePairs(t, o), (std::vector<std::pair<std::size_t, std::size_t>>{{0, 3}, {3, 6}, {6, 9}}));
  o.all_pairs = true;
  EXPECT_EQ(rpePairs(t, o).size(), 7u);
  o.delta = 2.5;
  EXPECT_THROW(rpePairs(t, o), InputError);
}

TEST(RpePairs, MetresFollowEvosPathRule) {
  // 0.4 m steps: the accumulated path first reaches 1 m at index 3 (1.2 m), then every 3 poses.
  const io::Trajectory t = straightLine(12, 0.4);
  RpeOptions o;
  o.delta = 1.0;
  o.unit = DeltaUnit::Meters;
  EXPECT_EQ(rpePairs(t, o), (std::vector<std::pair<std::size_t, std::size_t>>{{3, 6}, {6, 9}}));
  o.all_pairs = true;  // paths of 0.8 m and 1.2 m are both outside 1 m +- 10 %
  EXPECT_TRUE(rpePairs(t, o).empty());
  o.delta = 1.2;
  EXPECT_EQ(rpePairs(t, o).size(), 9u);
}

TEST(RpePairs, Seconds) {
  const io::Trajectory t = straightLine(25, 1.0);  // 10 Hz
  RpeOptions o;
  o.delta = 1.0;
  o.unit = DeltaUnit::Seconds;
  const auto pairs = rpePairs(t, o);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], (std::pair<std::size_t, std::size_t>{0, 10}));
  EXPECT_EQ(pairs[1], (std::pair<std::size_t, std::size_t>{10, 20}));
}

TEST(Rpe, KnownScaleErrorAndRotationDrift) {
  const io::Trajectory gt = straightLine(21, 1.0);
  io::Trajectory est = gt;
  // 10 % too long steps and 0.5 deg of yaw per frame.
  for (std::size_t i = 0; i < est.size(); ++i) {
    const double yaw = 0.5 * std::numbers::pi / 180.0 * static_cast<double>(i);
    est.poses[i] = SE3(so3::expQuat(Eigen::Vector3d(0, 0, yaw)), Eigen::Vector3d(1.1 * static_cast<double>(i), 0, 0));
  }
  const RpeResult r = computeRpe(gt, est);
  ASSERT_EQ(r.id_pairs.size(), 20u);
  EXPECT_NEAR(r.rotation.mean, 0.5, 1e-9);
  EXPECT_NEAR(r.rotation.max, 0.5, 1e-9);
  // Each relative motion: 1.1 m along the rotated x axis of pose i vs 1 m along x.
  for (std::size_t k = 0; k < r.id_pairs.size(); ++k) {
    const double yaw_i = 0.5 * std::numbers::pi / 180.0 * static_cast<double>(k);
    const Eigen::Vector3d est_rel = so3::exp(Eigen::Vector3d(0, 0, -yaw_i)) * Eigen::Vector3d(1.1, 0, 0);
    EXPECT_NEAR(r.translation_errors[k], (est_rel - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  }
}

TEST(Rpe, RigidAlignmentDoesNotChangeIt) {
  const io::Trajectory gt = makeFigureEight(20.0, 200.0);
  EstimatePerturbation p;
  p.frame.R = so3::exp(Eigen::Vector3d(0.4, 0.1, -2.0));
  p.frame.t = Eigen::Vector3d(1, 2, 3);
  const io::Trajectory est = perturbEstimate(gt, p);
  RpeOptions o;
  o.delta = 1.0;
  o.unit = DeltaUnit::Seconds;
  const RpeResult plain = computeRpe(gt, est, o);
  o.align = AlignMode::SE3;
  const RpeResult aligned = computeRpe(gt, est, o);
  EXPECT_NEAR(plain.translation.rmse, aligned.translation.rmse, 1e-12);
  EXPECT_NEAR(plain.rotation.rmse, aligned.rotation.rmse, 1e-9);
}

TEST(Rpe, NoOverlapOrNoPairsIsAnError) {
  const io::Trajectory gt = straightLine(5, 1.0);
  io::Trajectory later = gt;
  for (auto& s : later.stamps) s += 1000 * kNsPerSecond;
  EXPECT_THROW(computeRpe(gt, later), InputError);
  RpeOptions o;
  o.delta = 100;
  EXPECT_THROW(computeRpe(gt, gt, o), InputError);
}

}  // namespace
}  // namespace dlvins::eval
