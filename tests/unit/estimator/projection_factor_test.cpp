// Projection factor: GradientChecker on every block, zero residual for a consistent geometry.
#include "dlvins/estimator/factors/projection_factor.h"

#include <random>

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include "dlvins/core/se3.h"
#include "dlvins/core/so3.h"
#include "dlvins/estimator/pose_manifold.h"
#include "support/factor_checks.h"

namespace dlvins::estimator {
namespace {

using dlvins::testing::setPose;

struct Scene {
  SE3 T_W_Bi, T_W_Bj, T_B_C;
  Eigen::Vector3d landmark_W;
};

Scene randomScene(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const auto vec = [&](double s) { return Eigen::Vector3d(s * n(rng), s * n(rng), s * n(rng)); };
  Scene s;
  s.T_B_C = SE3(so3::expQuat(Eigen::Vector3d(-1.5, 0.0, -1.5) + vec(0.05)), vec(0.05));
  s.T_W_Bi = SE3(so3::expQuat(vec(0.5)), vec(1.0));
  s.T_W_Bj = s.T_W_Bi * SE3(so3::expQuat(vec(0.1)), vec(0.3));
  // A point 3-6 m in front of camera i.
  const SE3 T_W_Ci = s.T_W_Bi * s.T_B_C;
  s.landmark_W = T_W_Ci * Eigen::Vector3d(0.5 * n(rng), 0.5 * n(rng), 4.5 + n(rng));
  return s;
}

PlaneObservation observe(const SE3& T_W_C, const Eigen::Vector3d& p_W) {
  PlaneObservation o;
  const Eigen::Vector3d p_C = T_W_C.inverse() * p_W;
  o.point = p_C / p_C.z();
  return o;
}

TEST(ProjectionFactor, ZeroResidualForConsistentGeometry) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Scene s = randomScene(rng);
    const PlaneObservation oi = observe(s.T_W_Bi * s.T_B_C, s.landmark_W);
    const PlaneObservation oj = observe(s.T_W_Bj * s.T_B_C, s.landmark_W);
    const ProjectionFactor f(oi, oj, 460.0 / 1.5);
    double pi[7], pj[7], ex[7];
    setPose(pi, s.T_W_Bi);
    setPose(pj, s.T_W_Bj);
    setPose(ex, s.T_B_C);
    double inv_depth = 1.0 / ((s.T_W_Bi * s.T_B_C).inverse() * s.landmark_W).z();
    double td = 0.0;
    const double* params[] = {pi, pj, ex, &inv_depth, &td};
    Eigen::Vector2d r;
    ASSERT_TRUE(f.Evaluate(params, r.data(), nullptr));
    EXPECT_LT(r.norm(), 1e-9);
    inv_depth *= 1.1;
    ASSERT_TRUE(f.Evaluate(params, r.data(), nullptr));
    EXPECT_GT(r.norm(), 1e-3) << "a wrong depth is seen when the baseline is not zero";
  }
}

TEST(ProjectionFactor, JacobiansMatchNumericDifferentiation) {
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  PoseManifold pose;
  const std::vector<const ceres::Manifold*> manifolds = {&pose, &pose, &pose, nullptr, nullptr};
  for (int trial = 0; trial < 20; ++trial) {
    const Scene s = randomScene(rng);
    PlaneObservation oi = observe(s.T_W_Bi * s.T_B_C, s.landmark_W);
    PlaneObservation oj = observe(s.T_W_Bj * s.T_B_C, s.landmark_W);
    oi.velocity = Eigen::Vector2d(0.2 * n(rng), 0.2 * n(rng));
    oj.velocity = Eigen::Vector2d(0.2 * n(rng), 0.2 * n(rng));
    oi.td = 0.002;
    oj.td = -0.001;
    const ProjectionFactor f(oi, oj, 460.0 / 1.5);
    double pi[7], pj[7], ex[7];
    setPose(pi, s.T_W_Bi * SE3(so3::expQuat(Eigen::Vector3d(0.01, -0.02, 0.01)), Eigen::Vector3d(0.01, 0, 0)));
    setPose(pj, s.T_W_Bj);
    setPose(ex, s.T_B_C);
    double inv_depth = 0.9 / ((s.T_W_Bi * s.T_B_C).inverse() * s.landmark_W).z();
    double td = 0.004;
    const double* params[] = {pi, pj, ex, &inv_depth, &td};
    testing::expectJacobiansMatch(f, manifolds, params, 1e-6, 1e-8, "trial " + std::to_string(trial));
  }
}

TEST(StereoFactors, ZeroResidualAndJacobiansOnRandomStereoScenes) {
  std::mt19937 rng(21);
  std::normal_distribution<double> n(0.0, 1.0);
  PoseManifold pose;
  for (int trial = 0; trial < 20; ++trial) {
    const Scene s = randomScene(rng);
    // cam1: 11 cm to the right of cam0, slightly rotated (EuRoC-like).
    const SE3 T_B_C1 = s.T_B_C * SE3(so3::expQuat(Eigen::Vector3d(0.003, -0.01, 0.002)), Eigen::Vector3d(0.11, 0, 0));
    PlaneObservation o0 = observe(s.T_W_Bi * s.T_B_C, s.landmark_W);
    PlaneObservation o1_same = observe(s.T_W_Bi * T_B_C1, s.landmark_W);
    PlaneObservation o1_next = observe(s.T_W_Bj * T_B_C1, s.landmark_W);
    double pi[7], pj[7], e0[7], e1[7];
    setPose(pi, s.T_W_Bi);
    setPose(pj, s.T_W_Bj);
    setPose(e0, s.T_B_C);
    setPose(e1, T_B_C1);
    double inv_depth = 1.0 / ((s.T_W_Bi * s.T_B_C).inverse() * s.landmark_W).z();
    double td = 0.0;
    const StereoProjectionFactor across(o0, o1_next, 300.0);
    const SameFrameStereoFactor same(o0, o1_same, 300.0);
    Eigen::Vector2d r;
    const double* p_across[] = {pi, pj, e0, e1, &inv_depth, &td};
    const double* p_same[] = {e0, e1, &inv_depth, &td};
    ASSERT_TRUE(across.Evaluate(p_across, r.data(), nullptr));
    EXPECT_LT(r.norm(), 1e-9);
    ASSERT_TRUE(same.Evaluate(p_same, r.data(), nullptr));
    EXPECT_LT(r.norm(), 1e-9);
    // Perturbed and with velocities, for the Jacobians.
    o0.velocity = Eigen::Vector2d(0.2 * n(rng), 0.2 * n(rng));
    o1_next.velocity = Eigen::Vector2d(0.2 * n(rng), 0.2 * n(rng));
    o1_same.velocity = o0.velocity;
    const StereoProjectionFactor across_v(o0, o1_next, 300.0);
    const SameFrameStereoFactor same_v(o0, o1_same, 300.0);
    inv_depth *= 0.95;
    td = 0.003;
    setPose(e1, T_B_C1 * SE3(so3::expQuat(Eigen::Vector3d(0.01, 0.0, -0.01)), Eigen::Vector3d(0.005, 0.0, 0.0)));
    testing::expectJacobiansMatch(across_v, {&pose, &pose, &pose, &pose, nullptr, nullptr}, p_across, 1e-6, 1e-8,
                                  "across");
    testing::expectJacobiansMatch(same_v, {&pose, &pose, nullptr, nullptr}, p_same, 1e-6, 1e-8, "same");
  }
}

}  // namespace
}  // namespace dlvins::estimator
