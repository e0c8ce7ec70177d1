// Marginalization: on a linear Gaussian problem the prior reproduces the full solution and the
// marginal information exactly; on poses its Jacobians pass the GradientChecker.
#include "dlvins/estimator/marginalization/marginalization.h"

#include <random>

#include <ceres/autodiff_cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include "dlvins/core/se3.h"
#include "dlvins/core/so3.h"
#include "dlvins/estimator/factors/projection_factor.h"
#include "dlvins/estimator/pose_manifold.h"
#include "support/factor_checks.h"

namespace dlvins::estimator {
namespace {

/// r = A (x_b - x_a - d) (or A (x_b - d) for a unary prior), 3-vectors.
struct Linear {
  Eigen::Matrix3d A;
  Eigen::Vector3d d;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    for (int i = 0; i < 3; ++i) {
      r[i] = T(0);
      for (int j = 0; j < 3; ++j) r[i] += A(i, j) * (b[j] - a[j] - d[j]);
    }
    return true;
  }
};
struct Unary {
  Eigen::Matrix3d A;
  Eigen::Vector3d d;
  template <typename T>
  bool operator()(const T* x, T* r) const {
    for (int i = 0; i < 3; ++i) {
      r[i] = T(0);
      for (int j = 0; j < 3; ++j) r[i] += A(i, j) * (x[j] - d[j]);
    }
    return true;
  }
};

std::shared_ptr<ceres::CostFunction> between(const Linear& l) {
  return std::make_shared<ceres::AutoDiffCostFunction<Linear, 3, 3, 3>>(new Linear(l));
}
std::shared_ptr<ceres::CostFunction> unary(const Unary& u) {
  return std::make_shared<ceres::AutoDiffCostFunction<Unary, 3, 3>>(new Unary(u));
}

void solve(ceres::Problem& problem) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.function_tolerance = o.gradient_tolerance = o.parameter_tolerance = 1e-14;
  o.max_num_iterations = 50;
  ceres::Solver::Summary s;
  ceres::Solve(o, &problem, &s);
}

ceres::Problem::Options notOwning() {
  ceres::Problem::Options o;
  o.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return o;
}

TEST(Marginalization, LinearChainMatchesTheFullProblemExactly) {
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0.0, 1.0);
  const auto mat = [&] {
    Eigen::Matrix3d A;
    for (int i = 0; i < 9; ++i) A(i / 3, i % 3) = n(rng);
    return Eigen::Matrix3d(A + 3.0 * Eigen::Matrix3d::Identity());
  };
  const auto vec = [&] { return Eigen::Vector3d(n(rng), n(rng), n(rng)); };
  const auto prior0 = unary({mat(), vec()});
  const auto f01 = between({mat(), vec()});
  const auto f12 = between({mat(), vec()});
  const auto f12b = between({mat(), vec()});  // a second, conflicting measurement

  // Full problem.
  double x[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  {
    ceres::Problem full(notOwning());
    full.AddResidualBlock(prior0.get(), nullptr, x[0]);
    full.AddResidualBlock(f01.get(), nullptr, x[0], x[1]);
    full.AddResidualBlock(f12.get(), nullptr, x[1], x[2]);
    full.AddResidualBlock(f12b.get(), nullptr, x[1], x[2]);
    solve(full);
  }
  // Marginalize x0 at an arbitrary linearization point (exact for linear problems).
  double y[3][3] = {{0.3, -0.2, 0.1}, {1, 2, 3}, {0, 0, 0}};
  auto marg = std::make_shared<Marginalization>();
  marg->add({prior0, nullptr, {y[0]}, {0}});
  marg->add({f01, nullptr, {y[0], y[1]}, {0}});
  ASSERT_TRUE(marg->marginalize());
  ASSERT_EQ(marg->keptBlocks().size(), 1u);
  EXPECT_EQ(marg->keptBlocks()[0], y[1]);
  MarginalizationFactor prior(marg);
  {
    ceres::Problem reduced(notOwning());
    reduced.AddResidualBlock(&prior, nullptr, y[1]);
    reduced.AddResidualBlock(f12.get(), nullptr, y[1], y[2]);
    reduced.AddResidualBlock(f12b.get(), nullptr, y[1], y[2]);
    solve(reduced);
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(y[1][k], x[1][k], 1e-9);
    EXPECT_NEAR(y[2][k], x[2][k], 1e-9);
  }
  // The prior's information is the marginal information of x1 given {prior0, f01}: the inverse
  // of the x1 block of that sub-problem's covariance H^-1.
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  const Eigen::Matrix3d A0 = static_cast<const ceres::AutoDiffCostFunction<Unary, 3, 3>*>(prior0.get())->functor().A;
  const Eigen::Matrix3d A1 = static_cast<const ceres::AutoDiffCostFunction<Linear, 3, 3, 3>*>(f01.get())->functor().A;
  Eigen::Matrix<double, 3, 6> J1;
  J1 << -A1, A1;
  H.topLeftCorner<3, 3>() += A0.transpose() * A0;
  H += J1.transpose() * J1;
  const Eigen::Matrix3d marginal = H.inverse().bottomRightCorner<3, 3>().inverse();
  EXPECT_LT((marg->information() - marginal).norm(), 1e-9 * marginal.norm());
}

TEST(MarginalizationFactor, JacobiansOnPosesMatchNumericDifferentiation) {
  // Prior from two projection terms on (pose_i, pose_j, extrinsics, inverse depth, td),
  // marginalizing the inverse depths.
  std::mt19937 rng(8);
  std::normal_distribution<double> n(0.0, 1.0);
  double pose_i[7] = {0, 0, 0, 0, 0, 0, 1}, pose_j[7] = {0.3, 0.05, -0.02, 0.01, 0.02, -0.01, 1};
  Eigen::Map<Eigen::Quaterniond>(pose_j + 3).normalize();
  double ex[7] = {0.02, -0.06, 0.01, 0, 0, 0, 1};
  double td = 0.0;
  double depth[2] = {0.25, 0.2};
  auto marg = std::make_shared<Marginalization>();
  for (int k = 0; k < 2; ++k) {
    PlaneObservation oi, oj;
    oi.point = Eigen::Vector3d(0.1 * n(rng), 0.1 * n(rng), 1.0);
    oj.point = Eigen::Vector3d(0.1 * n(rng), 0.1 * n(rng), 1.0);
    auto cost = std::make_shared<ProjectionFactor>(oi, oj, 300.0);
    marg->add({cost, nullptr, {pose_i, pose_j, ex, &depth[k], &td}, {3}});
  }
  ASSERT_TRUE(marg->marginalize());
  ASSERT_EQ(marg->keptBlocks().size(), 4u);
  const MarginalizationFactor prior(marg);
  // Move away from the linearization point so the Minus Jacobians are exercised.
  pose_i[0] += 0.05;
  Eigen::Map<Eigen::Quaterniond> qi(pose_i + 3);
  qi = (qi * so3::expQuat(Eigen::Vector3d(0.1, -0.2, 0.05))).normalized();
  Eigen::Map<Eigen::Quaterniond> qj(pose_j + 3);
  qj = (qj * so3::expQuat(Eigen::Vector3d(-0.05, 0.1, 0.2))).normalized();
  td = 0.003;
  PoseManifold pose;
  const std::vector<const ceres::Manifold*> manifolds = {&pose, &pose, &pose, nullptr};
  const double* params[] = {pose_i, pose_j, ex, &td};
  testing::expectJacobiansMatch(prior, manifolds, params, 1e-6, 1e-7, "prior");
}

}  // namespace
}  // namespace dlvins::estimator
