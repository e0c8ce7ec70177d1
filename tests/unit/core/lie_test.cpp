#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/se3.h"
#include "dlvins/core/so3.h"

namespace dlvins {
namespace {

std::vector<Eigen::Vector3d> testRotationVectors() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> out = {Eigen::Vector3d::Zero(), Eigen::Vector3d(1e-9, -2e-9, 3e-9),
                                      Eigen::Vector3d(0.0, 0.0, std::numbers::pi - 1e-6),
                                      Eigen::Vector3d(2.0, -1.0, 0.5).normalized() * 3.0};
  for (int i = 0; i < 30; ++i) {
    Eigen::Vector3d axis(u(rng), u(rng), u(rng));
    out.push_back(axis.normalized() * (std::abs(u(rng)) * 3.1));
  }
  return out;
}

TEST(SO3, HatIsTheCrossProduct) {
  const Eigen::Vector3d a(0.3, -1.2, 2.0), b(-0.7, 0.4, 1.1);
  EXPECT_TRUE((so3::hat(a) * b).isApprox(a.cross(b)));
  EXPECT_TRUE(so3::vee(so3::hat(a)).isApprox(a));
}

TEST(SO3, ExpMatchesEigenAngleAxis) {
  for (const auto& w : testRotationVectors()) {
    if (w.norm() < 1e-6) continue;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    EXPECT_LT((so3::exp(w) - R).norm(), 1e-12);
  }
}

TEST(SO3, LogInvertsExp) {
  for (const auto& w : testRotationVectors()) EXPECT_LT((so3::log(so3::exp(w)) - w).norm(), 1e-9) << w.transpose();
}

TEST(SO3, RightJacobianMatchesNumericDifferentiation) {
  // exp(w + dw) = exp(w) exp(Jr dw): column k of Jr = log(exp(w)^T exp(w + h e_k)) / h.
  const double h = 1e-6;
  for (const auto& w : testRotationVectors()) {
    Eigen::Matrix3d numeric;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d d = h * Eigen::Vector3d::Unit(k);
      numeric.col(k) = (so3::log(so3::exp(w).transpose() * so3::exp(w + d)) -
                        so3::log(so3::exp(w).transpose() * so3::exp(w - d))) / (2 * h);
    }
    EXPECT_LT((so3::rightJacobian(w) - numeric).norm(), 1e-7) << w.transpose();
    EXPECT_LT((so3::rightJacobianInverse(w) * so3::rightJacobian(w) - Eigen::Matrix3d::Identity()).norm(), 1e-9);
    EXPECT_LT((so3::leftJacobianInverse(w) * so3::leftJacobian(w) - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  }
}

TEST(SO3, LeftJacobianMatchesNumericDifferentiation) {
  const double h = 1e-6;
  for (const auto& w : testRotationVectors()) {
    Eigen::Matrix3d numeric;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d d = h * Eigen::Vector3d::Unit(k);
      numeric.col(k) = (so3::log(so3::exp(w + d) * so3::exp(w).transpose()) -
                        so3::log(so3::exp(w - d) * so3::exp(w).transpose())) / (2 * h);
    }
    EXPECT_LT((so3::leftJacobian(w) - numeric).norm(), 1e-7);
  }
}

TEST(SO3, OrthonormalizeProjectsOntoRotations) {
  Eigen::Matrix3d M = so3::exp(Eigen::Vector3d(0.2, 0.5, -0.3));
  M(0, 1) += 1e-4;
  const Eigen::Matrix3d R = so3::orthonormalize(M);
  EXPECT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT((R - M).norm(), 1e-4);
}

TEST(SE3, ExpLogRoundTripAndGroupOps) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int i = 0; i < 50; ++i) {
    Vector6d xi;
    for (int k = 0; k < 6; ++k) xi[k] = u(rng);
    xi.tail<3>() = xi.tail<3>().normalized() * std::min(3.0, xi.tail<3>().norm());
    const SE3 T = SE3::exp(xi);
    EXPECT_LT((T.log() - xi).norm(), 1e-9);
    const SE3 I = T * T.inverse();
    EXPECT_LT(I.translation().norm(), 1e-12);
    EXPECT_LT(so3::angle(I.quaternion()), 1e-12);
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    EXPECT_TRUE((T * p).isApprox((T.matrix() * p.homogeneous()).head<3>(), 1e-12));
    EXPECT_TRUE(SE3::fromMatrix(T.matrix()).matrix().isApprox(T.matrix(), 1e-12));
  }
}

TEST(SE3, ExpOfPureTranslationAndPureRotation) {
  Vector6d xi = Vector6d::Zero();
  xi.head<3>() = Eigen::Vector3d(1, 2, 3);
  EXPECT_TRUE(SE3::exp(xi).translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  // A screw motion: rotate pi/2 about z while "moving" 1 along x gives a point on the circle arc.
  xi << 1.0, 0.0, 0.0, 0.0, 0.0, std::numbers::pi / 2;
  const Eigen::Vector3d t = SE3::exp(xi).translation();
  EXPECT_NEAR(t.x(), 2.0 / std::numbers::pi, 1e-12);
  EXPECT_NEAR(t.y(), 2.0 / std::numbers::pi, 1e-12);
}

TEST(SE3, InterpolationHitsEndpointsAndFollowsTheGeodesic) {
  const SE3 a(so3::expQuat(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 0, 0));
  const SE3 b(so3::expQuat(Eigen::Vector3d(-0.4, 0.1, 1.0)), Eigen::Vector3d(0, 2, 1));
  EXPECT_TRUE(interpolate(a, b, 0.0).matrix().isApprox(a.matrix(), 1e-12));
  EXPECT_TRUE(interpolate(a, b, 1.0).matrix().isApprox(b.matrix(), 1e-12));
  // Halfway twice is the whole way.
  const SE3 m = interpolate(a, b, 0.5);
  const SE3 d = m.inverse() * b;
  const SE3 e = a.inverse() * m;
  EXPECT_LT((d.log() - e.log()).norm(), 1e-12);
  const SE3 md = interpolateDecoupled(a, b, 0.5);
  EXPECT_TRUE(md.translation().isApprox(Eigen::Vector3d(0.5, 1.0, 0.5)));
  EXPECT_NEAR(so3::angle(a.quaternion().conjugate() * md.quaternion()),
              so3::angle(md.quaternion().conjugate() * b.quaternion()), 1e-12);
}

}  // namespace
}  // namespace dlvins
