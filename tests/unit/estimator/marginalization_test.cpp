// Marginalization: on a linear Gaussian problem the prior reproduces the full solution and the
// marginal information exactly; on poses its Jacobians pass the GradientChecker.
#include "dlvins/estimator/marginalization/marginalization.h"

#include <memory>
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

/// r = A x_a + a l + B x_b - c (2 rows): a landmark-like scalar l seen from two 3-blocks.
struct Observation {
  Eigen::Matrix<double, 2, 3> A, B;
  Eigen::Vector2d a, c;
  template <typename T>
  bool operator()(const T* xa, const T* s, const T* xb, T* r) const {
    for (int i = 0; i < 2; ++i) {
      r[i] = a[i] * s[0] - c[i];
      for (int j = 0; j < 3; ++j) r[i] += A(i, j) * xa[j] + B(i, j) * xb[j];
    }
    return true;
  }
};

/// r = s_a + 2 s_b - 1: two scalars in one term.
struct Pair {
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    r[0] = a[0] + T(2) * b[0] - T(1);
    return true;
  }
};

// Dropped: a 3-block x0 and scalars (inverse depths) seen from x0, x1, x2, two of them sharing a
// term; kept: x1, x2. The prior's information and gradient equal the dense Schur complement of the
// linear problem's normal equations.
TEST(Marginalization, ScalarLandmarksEliminateAsTheDenseSchurComplement) {
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  double x[3][3] = {{0.1, 0.2, 0.3}, {1, -1, 0.5}, {0, 2, 1}};
  double s[6] = {0.5, 1.0, 0.2, 0.8, 1.5, 0.3};
  auto marg = std::make_shared<Marginalization>();
  // Full-dimensional normal equations over (s0..s5, x0 | x1, x2): 6 + 3 + 6 = 15.
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(15, 15);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(15);  // J^T r
  std::vector<std::shared_ptr<ceres::CostFunction>> costs;
  const auto col = [](int block) { return block < 0 ? 6 + 3 * (-block - 1) : block; };  // x_k = -(k + 1)
  const auto observe = [&](int xa, int si, int xb) {
    Observation o;
    for (int i = 0; i < 6; ++i) o.A(i / 3, i % 3) = n(rng), o.B(i / 3, i % 3) = n(rng);
    o.a = Eigen::Vector2d(n(rng), n(rng)) + Eigen::Vector2d(2, 2);
    o.c = Eigen::Vector2d(n(rng), n(rng));
    costs.push_back(std::make_shared<ceres::AutoDiffCostFunction<Observation, 2, 3, 1, 3>>(new Observation(o)));
    double* pa = x[-xa - 1];
    double* pb = x[-xb - 1];
    std::vector<int> dropped = {1};
    if (xa == -1) dropped.push_back(0);
    if (xb == -1) dropped.push_back(2);
    marg->add({costs.back(), nullptr, {pa, &s[si], pb}, dropped});
    Eigen::Matrix<double, 2, 15> J = Eigen::Matrix<double, 2, 15>::Zero();
    J.block<2, 3>(0, col(xa)) += o.A;
    J.col(si) += o.a;
    J.block<2, 3>(0, col(xb)) += o.B;
    Eigen::Vector2d r = o.a * s[si] - o.c;
    r += o.A * Eigen::Map<Eigen::Vector3d>(pa) + o.B * Eigen::Map<Eigen::Vector3d>(pb);
    H += J.transpose() * J;
    g += J.transpose() * r;
  };
  for (int i = 0; i < 5; ++i) observe(-1, i, i % 2 ? -2 : -3);
  observe(-2, 5, -3);  // a dropped scalar seen from kept blocks only
  // Two dropped scalars in one term (they are then eliminated jointly).
  costs.push_back(std::make_shared<ceres::AutoDiffCostFunction<Pair, 1, 1, 1>>(new Pair));
  marg->add({costs.back(), nullptr, {&s[3], &s[4]}, {0, 1}});
  {
    Eigen::Matrix<double, 1, 15> J = Eigen::Matrix<double, 1, 15>::Zero();
    J(3) = 1, J(4) = 2;
    H += J.transpose() * J;
    g += J.transpose() * (s[3] + 2 * s[4] - 1) * Eigen::Matrix<double, 1, 1>::Ones();
  }
  ASSERT_TRUE(marg->marginalize());
  ASSERT_EQ(marg->keptBlocks().size(), 2u);
  // Kept order: first seen, x2 (-3) is seen before x1 (-2) by the first observation.
  const bool x2_first = marg->keptBlocks()[0] == x[2];
  const Eigen::MatrixXd Hdd = H.topLeftCorner(9, 9), Hkd = H.bottomLeftCorner(6, 9);
  Eigen::MatrixXd schur = H.bottomRightCorner(6, 6) - Hkd * Hdd.inverse() * Hkd.transpose();
  Eigen::VectorXd gk = g.tail(6) - Hkd * Hdd.inverse() * g.head(9);
  if (x2_first) {
    Eigen::PermutationMatrix<6> swap;
    swap.indices() << 3, 4, 5, 0, 1, 2;
    schur = swap.transpose() * schur * swap;
    gk = swap.transpose() * gk;
  }
  EXPECT_LT((marg->information() - schur).norm(), 1e-9 * schur.norm());
  const Eigen::VectorXd prior_gradient = marg->jacobian().transpose() * marg->residual();
  EXPECT_LT((prior_gradient - gk).norm(), 1e-9 * gk.norm());
}

// Only relative terms: the kept information has the 3-dimensional translation gauge as its null
// space. The factorization keeps J^T J and J^T r of the dense Schur complement, finite, with the
// gauge as zero rows (rank 3 of 6).
TEST(Marginalization, GaugeFreedomGivesARankDeficientPriorWithoutLoss) {
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0.0, 1.0);
  double x[3][3] = {{0.1, 0.2, 0.3}, {1, -1, 0.5}, {0, 2, 1}};
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(9, 9);  // over x0 | x1, x2
  Eigen::VectorXd g = Eigen::VectorXd::Zero(9);
  auto marg = std::make_shared<Marginalization>();
  std::vector<std::shared_ptr<ceres::CostFunction>> costs;
  const auto relate = [&](int a, int b) {
    Linear l;
    for (int i = 0; i < 9; ++i) l.A(i / 3, i % 3) = n(rng);
    l.d = Eigen::Vector3d(n(rng), n(rng), n(rng));
    costs.push_back(between(l));
    std::vector<int> dropped;
    if (a == 0) dropped.push_back(0);
    marg->add({costs.back(), nullptr, {x[a], x[b]}, dropped});
    Eigen::Matrix<double, 3, 9> J = Eigen::Matrix<double, 3, 9>::Zero();
    J.block<3, 3>(0, 3 * a) = -l.A;
    J.block<3, 3>(0, 3 * b) = l.A;
    const Eigen::Vector3d r =
        l.A * (Eigen::Map<Eigen::Vector3d>(x[b]) - Eigen::Map<Eigen::Vector3d>(x[a]) - l.d);
    H += J.transpose() * J;
    g += J.transpose() * r;
  };
  relate(0, 1);
  relate(0, 2);
  relate(1, 2);
  ASSERT_TRUE(marg->marginalize());
  ASSERT_EQ(marg->keptBlocks()[0], x[1]);
  const Eigen::MatrixXd Hdd = H.topLeftCorner(3, 3), Hkd = H.bottomLeftCorner(6, 3);
  const Eigen::MatrixXd schur = H.bottomRightCorner(6, 6) - Hkd * Hdd.inverse() * Hkd.transpose();
  const Eigen::VectorXd gk = g.tail(6) - Hkd * Hdd.inverse() * g.head(3);
  ASSERT_TRUE(marg->jacobian().allFinite());
  ASSERT_TRUE(marg->residual().allFinite());
  EXPECT_LT((marg->information() - schur).norm(), 1e-9 * schur.norm());
  EXPECT_LT((marg->jacobian().transpose() * marg->residual() - gk).norm(), 1e-9 * gk.norm());
  Eigen::FullPivLU<Eigen::MatrixXd> lu(marg->jacobian());
  lu.setThreshold(1e-9);
  EXPECT_EQ(lu.rank(), 3);
  // The gauge direction (x1 and x2 moved together) costs nothing.
  Eigen::VectorXd shift(6);
  shift << 1, 2, 3, 1, 2, 3;
  EXPECT_LT((marg->jacobian() * shift).norm(), 1e-9 * marg->jacobian().norm());
}

// A prior keeps J, r0 and x0 only: the terms it was built from, the previous prior among them, are
// released, so the priors of a sliding window do not chain up (O(frames) memory, issue 21). The
// prior built on a released one is still exact: on a linear chain it equals marginalizing both
// states at once.
TEST(Marginalization, ReleasesItsTermsAndThePreviousPrior) {
  std::mt19937 rng(11);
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
  double x[3][3] = {{0.1, 0.2, -0.3}, {1, -1, 0.5}, {2, 0, 1}};

  auto first = std::make_shared<Marginalization>();
  first->add({prior0, nullptr, {x[0]}, {0}});
  first->add({f01, nullptr, {x[0], x[1]}, {0}});
  EXPECT_EQ(first->pendingTerms(), 2u);
  ASSERT_TRUE(first->marginalize());
  EXPECT_EQ(first->pendingTerms(), 0u);
  EXPECT_EQ(f01.use_count(), 1) << "the first prior still holds its term";

  auto second = std::make_shared<Marginalization>();
  second->add({std::make_shared<MarginalizationFactor>(first), nullptr, first->keptBlocks(), {0}});
  second->add({f12, nullptr, {x[1], x[2]}, {0}});
  ASSERT_TRUE(second->marginalize());
  EXPECT_EQ(second->pendingTerms(), 0u);
  const std::weak_ptr<Marginalization> first_seen = first;
  first.reset();
  EXPECT_TRUE(first_seen.expired()) << "the second prior keeps the first alive";

  Marginalization both;
  both.add({prior0, nullptr, {x[0]}, {0}});
  both.add({f01, nullptr, {x[0], x[1]}, {0, 1}});
  both.add({f12, nullptr, {x[1], x[2]}, {0}});
  ASSERT_TRUE(both.marginalize());
  ASSERT_EQ(second->keptBlocks().size(), 1u);
  EXPECT_EQ(second->keptBlocks()[0], x[2]);
  EXPECT_TRUE(second->information().isApprox(both.information(), 1e-9))
      << second->information() << "\nvs\n" << both.information();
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
