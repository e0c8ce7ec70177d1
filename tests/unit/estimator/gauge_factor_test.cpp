// Gauge factor: numeric Jacobians, and it sees exactly the 4 unobservable directions (position,
// yaw about gravity) and nothing of the attitude's tilt.
#include "dlvins/estimator/factors/gauge_factor.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/se3.h"
#include "dlvins/core/so3.h"
#include "dlvins/estimator/pose_manifold.h"
#include "support/factor_checks.h"

namespace dlvins::estimator {
namespace {

using dlvins::testing::setPose;

Eigen::Vector4d residual(const GaugeFactor& f, const SE3& T) {
  double block[7];
  setPose(block, T);
  const double* params[] = {block};
  Eigen::Vector4d r;
  EXPECT_TRUE(f.Evaluate(params, r.data(), nullptr));
  return r;
}

TEST(GaugeFactor, JacobiansMatchNumericDifferentiation) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  const auto vec = [&](double s) { return Eigen::Vector3d(s * n(rng), s * n(rng), s * n(rng)); };
  const PoseManifold manifold;
  for (int trial = 0; trial < 10; ++trial) {
    const SE3 T0(so3::expQuat(vec(1.0)), vec(2.0));
    const GaugeFactor f(T0.translation(), T0.quaternion(), 0.01, 0.02);
    const SE3 T = T0 * SE3(so3::expQuat(vec(0.2)), vec(0.3));
    double block[7];
    setPose(block, T);
    const double* params[] = {block};
    dlvins::testing::expectJacobiansMatch(f, {&manifold}, params, 1e-6, 1e-9, "gauge");
  }
}

TEST(GaugeFactor, SeesPositionAndYawButNotTilt) {
  const SE3 T0(so3::expQuat(Eigen::Vector3d(0.3, -0.2, 1.1)), Eigen::Vector3d(1, 2, 3));
  const double sp = 0.01, sy = 0.02;
  const GaugeFactor f(T0.translation(), T0.quaternion(), sp, sy);
  EXPECT_LT(residual(f, T0).norm(), 1e-12);
  // A yaw of psi about world z: r_yaw = psi / sigma (to first order), position untouched.
  const double psi = 1e-3;
  const SE3 yawed(so3::expQuat(Eigen::Vector3d(0, 0, psi)) * T0.quaternion(), T0.translation());
  EXPECT_NEAR(residual(f, yawed)(3), psi / sy, 1e-6);
  EXPECT_LT(residual(f, yawed).head<3>().norm(), 1e-12);
  // A tilt (world x or y axis) leaves the residual at zero to first order.
  for (const Eigen::Vector3d axis : {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()}) {
    const SE3 tilted(so3::expQuat(1e-3 * axis) * T0.quaternion(), T0.translation());
    EXPECT_LT(std::abs(residual(f, tilted)(3)), 1e-5) << axis.transpose();
  }
  // Position offsets: (p - p0) / sigma_p.
  const SE3 moved(T0.quaternion(), T0.translation() + Eigen::Vector3d(0.001, -0.002, 0.003));
  EXPECT_TRUE(residual(f, moved).head<3>().isApprox(Eigen::Vector3d(0.1, -0.2, 0.3), 1e-9));
}

}  // namespace
}  // namespace dlvins::estimator
