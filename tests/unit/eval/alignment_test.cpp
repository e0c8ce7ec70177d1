#include "dlvins/eval/alignment.h"

#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"

namespace dlvins::eval {
namespace {

Eigen::Matrix3Xd randomPoints(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) p.col(i) = Eigen::Vector3d(u(rng), u(rng), 0.3 * u(rng));
  return p;
}

Eigen::Matrix3Xd transform(const Similarity& s, const Eigen::Matrix3Xd& p) {
  Eigen::Matrix3Xd out(3, p.cols());
  for (int i = 0; i < p.cols(); ++i) out.col(i) = s.apply(Eigen::Vector3d(p.col(i)));
  return out;
}

TEST(Alignment, Se3RecoversAKnownRigidTransform) {
  const Eigen::Matrix3Xd est = randomPoints(50, 1);
  Similarity truth;
  truth.R = so3::exp(Eigen::Vector3d(0.3, -0.8, 2.5));
  truth.t = Eigen::Vector3d(4.0, -2.0, 0.7);
  const auto s = align(AlignMode::SE3, est, transform(truth, est));
  ASSERT_TRUE(s.has_value());
  EXPECT_LT((s->R - truth.R).norm(), 1e-12);
  EXPECT_LT((s->t - truth.t).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(s->scale, 1.0);
}

TEST(Alignment, Sim3RecoversScale) {
  const Eigen::Matrix3Xd est = randomPoints(40, 2);
  Similarity truth;
  truth.R = so3::exp(Eigen::Vector3d(-1.0, 0.2, 0.1));
  truth.t = Eigen::Vector3d(-3.0, 1.0, 2.0);
  truth.scale = 2.75;
  const auto s = align(AlignMode::Sim3, est, transform(truth, est));
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->scale, 2.75, 1e-12);
  EXPECT_LT((s->R - truth.R).norm(), 1e-12);
  EXPECT_LT((s->t - truth.t).norm(), 1e-11);
}

TEST(Alignment, Se3HandlesReflectionCaseWithoutReturningAReflection) {
  // Planar points: the SVD sign correction must keep det(R) = +1.
  Eigen::Matrix3Xd est = randomPoints(30, 3);
  est.row(2).setZero();
  Similarity truth;
  truth.R = so3::exp(Eigen::Vector3d(0.0, 3.0, 0.0));
  const auto s = align(AlignMode::SE3, est, transform(truth, est));
  ASSERT_TRUE(s.has_value());
  EXPECT_NEAR(s->R.determinant(), 1.0, 1e-12);
  EXPECT_LT((s->R - truth.R).norm(), 1e-9);
}

TEST(Alignment, PosYawRecoversYawAndPositionOnly) {
  const Eigen::Matrix3Xd est = randomPoints(60, 4);
  Similarity truth;
  truth.R = so3::exp(Eigen::Vector3d(0.0, 0.0, -2.2));
  truth.t = Eigen::Vector3d(1.0, 2.0, 3.0);
  const auto s = align(AlignMode::PosYaw, est, transform(truth, est));
  ASSERT_TRUE(s.has_value());
  EXPECT_LT((s->R - truth.R).norm(), 1e-12);
  EXPECT_LT((s->t - truth.t).norm(), 1e-12);
  // With roll in the truth, posyaw cannot absorb it: residuals remain, but R stays a z rotation.
  truth.R = so3::exp(Eigen::Vector3d(0.2, 0.0, 1.0));
  const auto tilted = align(AlignMode::PosYaw, est, transform(truth, est));
  ASSERT_TRUE(tilted.has_value());
  EXPECT_NEAR(tilted->R(2, 2), 1.0, 1e-12);
  EXPECT_NEAR(so3::log(tilted->R).z(), 1.0, 0.1);
}

TEST(Alignment, PosYawIsTheBestYawInLeastSquares) {
  const Eigen::Matrix3Xd est = randomPoints(25, 5);
  Eigen::Matrix3Xd gt = transform({so3::exp(Eigen::Vector3d(0.05, -0.03, 0.7)), Eigen::Vector3d(1, 1, 0), 1.0}, est);
  gt += 0.05 * randomPoints(25, 6);
  const auto s = align(AlignMode::PosYaw, est, gt);
  ASSERT_TRUE(s.has_value());
  const auto cost = [&](const Similarity& sim) { return (transform(sim, est) - gt).squaredNorm(); };
  const double best = cost(*s);
  for (const double d : {-1e-3, 1e-3}) {
    Similarity perturbed = *s;
    perturbed.R = so3::exp(Eigen::Vector3d(0, 0, d)) * s->R;
    const Eigen::Vector3d mean_e = est.rowwise().mean(), mean_g = gt.rowwise().mean();
    perturbed.t = mean_g - perturbed.R * mean_e;
    EXPECT_GT(cost(perturbed), best);
  }
}

TEST(Alignment, NoneIsIdentity) {
  const Eigen::Matrix3Xd est = randomPoints(5, 7);
  const auto s = align(AlignMode::None, est, est * 2.0);
  ASSERT_TRUE(s.has_value());
  EXPECT_TRUE(s->R.isIdentity());
  EXPECT_TRUE(s->t.isZero());
}

TEST(Alignment, DegenerateSetsAreReported) {
  std::string why;
  Eigen::Matrix3Xd one(3, 1);
  one << 1, 2, 3;
  EXPECT_FALSE(align(AlignMode::SE3, one, one, &why).has_value());
  EXPECT_NE(why.find("cannot be aligned"), std::string::npos);
  Eigen::Matrix3Xd same(3, 4);
  same.colwise() = Eigen::Vector3d(1, 2, 3);
  EXPECT_FALSE(align(AlignMode::SE3, same, same, &why).has_value());
  EXPECT_NE(why.find("degenerate"), std::string::npos);
}

TEST(Alignment, ParsesModeNames) {
  EXPECT_EQ(parseAlignMode("posyaw"), AlignMode::PosYaw);
  EXPECT_EQ(alignModeName(AlignMode::Sim3), "sim3");
  EXPECT_THROW(parseAlignMode("se2"), InputError);
}

}  // namespace
}  // namespace dlvins::eval
