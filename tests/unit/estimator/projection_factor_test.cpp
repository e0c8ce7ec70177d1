// Projection factor: GradientChecker on every block, zero residual for a consistent geometry.
#include "dlvins/estimator/factors/projection_factor.h"

#include <algorithm>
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

TEST(ProjectionFactor, TheTrueTimeOffsetMovesObservationsToTheStateTimes) {
  // The body shakes (hand-held-like, 1.2 Hz). Frame k's state sits at IMU time s_k + td_k (its
  // image stamp s_k plus the td it was integrated with), while its image was taken at IMU time
  // s_k + td_true. With the image-plane velocities at capture, the factor at td = td_true sees
  // (to first order) the observations of the state times, so the geometry's residual nearly
  // vanishes. A wrong td shifts both observations by the same td_true - td, which the residual
  // sees where the motion differs between the frames (as here: the shake's phase changes).
  std::mt19937 rng(17);
  std::normal_distribution<double> n(0.0, 1.0);
  const double td_true = 0.015, two_pi_f = 2.0 * M_PI * 1.2;
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Vector3d a = 0.3 * Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();  // [rad]
    const Eigen::Vector3d b = 0.1 * Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();  // [m]
    const SE3 T0(so3::expQuat(Eigen::Vector3d(0.2 * n(rng), 0.2 * n(rng), 0.2 * n(rng))), Eigen::Vector3d::Zero());
    const SE3 T_B_C(so3::expQuat(Eigen::Vector3d(-1.5, 0.0, -1.5)), Eigen::Vector3d(0.02, -0.06, 0.01));
    const auto body = [&](double t) {
      return SE3(T0.quaternion() * so3::expQuat(a * std::sin(two_pi_f * t)), b * std::sin(two_pi_f * t + 1.0));
    };
    const Eigen::Vector3d p_W = body(0.0) * T_B_C * Eigen::Vector3d(0.4 * n(rng), 0.3 * n(rng), 4.0 + 0.5 * n(rng));
    const auto project = [&](double t) {
      const Eigen::Vector3d p_C = (body(t) * T_B_C).inverse() * p_W;
      return Eigen::Vector3d(p_C / p_C.z());
    };
    const double s_i = 0.0, s_j = 0.2, td_i = 0.004, td_j = -0.002;
    const auto observe_at = [&](double stamp, double td_frame) {
      PlaneObservation o;
      const double taken = stamp + td_true, h = 1e-6;
      o.point = project(taken);
      o.velocity = ((project(taken + h) - project(taken - h)) / (2 * h)).head<2>();
      o.td = td_frame;
      return o;
    };
    const PlaneObservation oi = observe_at(s_i, td_i), oj = observe_at(s_j, td_j);
    const ProjectionFactor f(oi, oj, 460.0 / 1.5);
    double pi[7], pj[7], ex[7];
    setPose(pi, body(s_i + td_i));
    setPose(pj, body(s_j + td_j));
    setPose(ex, T_B_C);
    // The landmark's depth in camera i at its state time.
    double inv_depth = 1.0 / ((body(s_i + td_i) * T_B_C).inverse() * p_W).z();
    double td = td_true;
    const double* params[] = {pi, pj, ex, &inv_depth, &td};
    const auto residual = [&](double value) {
      td = value;
      Eigen::Vector2d r;
      EXPECT_TRUE(f.Evaluate(params, r.data(), nullptr));
      return r.norm();
    };
    const double at_truth = residual(td_true);
    const double wrong = std::min(residual(td_true - 0.01), residual(td_true + 0.01));
    EXPECT_GT(wrong, 0.5) << "10 ms of this shake move the point by about a pixel or more; trial " << trial;
    EXPECT_LT(at_truth, 0.2 * wrong) << "trial " << trial;
    ::testing::Test::RecordProperty("residual_ratio_" + std::to_string(trial), std::to_string(at_truth / wrong));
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
    // Observations integrated with another td than the current one (VINS's td_i).
    o0.td = o1_same.td = 0.001;
    o1_next.td = -0.002;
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
