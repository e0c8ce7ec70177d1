// IMU factor: analytic Jacobians against numeric differentiation (Ceres GradientChecker) on the
// pose manifold, and a residual that vanishes at the simulator's truth.
#include "dlvins/estimator/factors/bias_prior_factor.h"
#include "dlvins/estimator/factors/imu_factor.h"

#include <random>

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include "dlvins/core/so3.h"
#include "dlvins/estimator/pose_manifold.h"
#include "dlvins/sim/imu_synthesizer.h"
#include "dlvins/sim/motion_profile.h"
#include "support/factor_checks.h"

namespace dlvins::estimator {
namespace {

using dlvins::testing::setPose;

const Eigen::Vector3d kGravity(0.0, 0.0, -9.81);

struct Blocks {
  double pose_i[7], sb_i[9], pose_j[7], sb_j[9];
  std::vector<const double*> pointers() const { return {pose_i, sb_i, pose_j, sb_j}; }
};

void setSpeedBias(double* block, const Eigen::Vector3d& v, const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) {
  Eigen::Map<Eigen::Matrix<double, 9, 1>> sb(block);
  sb << v, ba, bg;
}

struct Fixture {
  sim::Motion motion;
  sim::ImuSequence imu;
  std::unique_ptr<imu::Preintegration> pre;
  std::size_t from = 600, to = 700;  // 0.5 s, in the hand-held shake
};

sim::Motion handheld() {
  sim::MotionOptions mo;
  mo.preset = "handheld";
  mo.duration_s = 8.0;
  return sim::buildMotion(mo);
}

Fixture makeFixture(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) {
  Fixture f{handheld(), {}, nullptr};
  sim::ImuSynthOptions io;
  io.noise_free = true;
  f.imu = sim::synthesizeImu(f.motion.spline, f.motion.begin_ns, f.motion.end_ns, io);
  f.pre = std::make_unique<imu::Preintegration>(f.imu.samples[f.from], ba, bg);
  for (std::size_t k = f.from + 1; k <= f.to; ++k) f.pre->push(f.imu.samples[k]);
  return f;
}

Blocks truthBlocks(const Fixture& f) {
  Blocks b;
  const auto si = f.motion.spline.sample(f.imu.samples[f.from].t_ns);
  const auto sj = f.motion.spline.sample(f.imu.samples[f.to].t_ns);
  setPose(b.pose_i, si.T_W_B);
  setPose(b.pose_j, sj.T_W_B);
  setSpeedBias(b.sb_i, si.v_W, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  setSpeedBias(b.sb_j, sj.v_W, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  return b;
}

TEST(ImuFactor, ResidualVanishesAtTheTruth) {
  const Fixture f = makeFixture(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const ImuFactor factor(f.pre.get(), kGravity);
  const Blocks b = truthBlocks(f);
  Eigen::Matrix<double, 15, 1> r;
  const auto params = b.pointers();
  ASSERT_TRUE(factor.Evaluate(params.data(), r.data(), nullptr));
  // Whitened: the truth sits well inside one standard deviation of the IMU noise.
  EXPECT_LT(r.norm(), 1.0);
  // A 2 cm position error of j is many standard deviations away.
  Blocks moved = b;
  moved.pose_j[0] += 0.02;
  const auto params2 = moved.pointers();
  ASSERT_TRUE(factor.Evaluate(params2.data(), r.data(), nullptr));
  EXPECT_GT(r.norm(), 10.0);
}

TEST(ImuFactor, JacobiansMatchNumericDifferentiation) {
  const Fixture f = makeFixture(Eigen::Vector3d(0.03, -0.02, 0.05), Eigen::Vector3d(0.002, -0.001, 0.003));
  const ImuFactor factor(f.pre.get(), kGravity);
  PoseManifold pose_manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&pose_manifold, nullptr, &pose_manifold, nullptr};
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 10; ++trial) {
    Blocks b = truthBlocks(f);
    // Away from the truth (and from the linearization biases) so every term is exercised.
    for (double* p : {b.pose_i, b.pose_j})
      for (int k = 0; k < 3; ++k) p[k] += 0.05 * n(rng);
    for (double* q : {b.pose_i + 3, b.pose_j + 3}) {
      Eigen::Map<Eigen::Quaterniond> quat(q);
      quat = (quat * so3::expQuat(0.05 * Eigen::Vector3d(n(rng), n(rng), n(rng)))).normalized();
    }
    for (double* s : {b.sb_i, b.sb_j})
      for (int k = 0; k < 9; ++k) s[k] += (k < 3 ? 0.1 : k < 6 ? 0.02 : 0.002) * n(rng);
    const auto params = b.pointers();
    testing::expectJacobiansMatch(factor, manifolds, params.data(), 1e-5, 1e-8, "imu trial " + std::to_string(trial));
  }
}

TEST(AccelBiasPriorFactor, ResidualIsTheWhitenedBiasOffsetAndJacobiansMatchNumeric) {
  const AccelBiasPriorFactor factor(Eigen::Vector3d(0.1, -0.2, 0.05), 0.1);
  double sb[9] = {0.3, -0.1, 0.2, 0.15, -0.1, 0.0, 0.01, 0.02, -0.01};
  const double* params[] = {sb};
  double r[3];
  ASSERT_TRUE(factor.Evaluate(params, r, nullptr));
  EXPECT_NEAR(r[0], (0.15 - 0.1) / 0.1, 1e-12);
  EXPECT_NEAR(r[1], (-0.1 + 0.2) / 0.1, 1e-12);
  EXPECT_NEAR(r[2], (0.0 - 0.05) / 0.1, 1e-12);
  testing::expectJacobiansMatch(factor, {nullptr}, params, 1e-6, 1e-9, "bias prior");
}

}  // namespace
}  // namespace dlvins::estimator
