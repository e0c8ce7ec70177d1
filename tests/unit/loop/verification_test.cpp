// Geometric verification of loop candidates against a known relative pose.
#include <random>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "dlvins/core/so3.h"
#include "dlvins/loop/verification.h"

namespace dlvins::loop {
namespace {

using Bits = std::array<std::uint64_t, 4>;

/// A candidate keyframe with `n` landmarks in front of its cam0 and a query keyframe at
/// T_candidate_query that sees the same landmarks (descriptors with a few flipped bits), plus
/// `clutter` query corners that match nothing.
struct Scene {
  CandidateView candidate;
  QueryView query;
  SE3 T_B_C0;
  SE3 T_candidate_query;
};

Scene makeScene(int n, int clutter, const SE3& T_candidate_query, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Scene s;
  // EuRoC-like: the camera looks along body z, slightly offset.
  s.T_B_C0 = SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY())), Eigen::Vector3d(0.02, -0.06, 0.01));
  s.T_candidate_query = T_candidate_query;
  const SE3 T_C_Bc = s.T_B_C0.inverse();
  const SE3 T_Cq_Bc = (T_candidate_query * s.T_B_C0).inverse();
  const auto randomBits = [&] { return Bits{rng(), rng(), rng(), rng()}; };
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p_C(2.0 * u(rng), 1.5 * u(rng), 4.0 + 2.0 * u(rng));
    const Eigen::Vector3d p_B = s.T_B_C0 * p_C;
    const Eigen::Vector3d in_c = T_C_Bc * p_B, in_q = T_Cq_Bc * p_B;
    if (in_q.z() < 0.5) continue;
    const Bits d = randomBits();
    s.candidate.normalized.push_back(in_c.head<2>() / in_c.z());
    s.candidate.p_B.push_back(p_B);
    s.candidate.descriptors.binary.push_back(d);
    Bits noisy = d;
    for (int f = 0; f < 12; ++f) noisy[static_cast<std::size_t>(rng() % 4)] ^= (1ULL << (rng() % 64));
    // Half a pixel of noise at the virtual focal.
    s.query.normalized.push_back(in_q.head<2>() / in_q.z() + Eigen::Vector2d(u(rng), u(rng)) * 0.5 / 460.0);
    s.query.descriptors.binary.push_back(noisy);
  }
  for (int i = 0; i < clutter; ++i) {
    s.query.normalized.emplace_back(0.6 * u(rng), 0.4 * u(rng));
    s.query.descriptors.binary.push_back(randomBits());
  }
  return s;
}

SE3 revisit() {
  return {Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, 1.0, 0.1).normalized())),
          Eigen::Vector3d(0.4, -0.2, 0.3)};
}

TEST(LoopVerification, RecoversTheRelativePoseOfARevisit) {
  const Scene s = makeScene(120, 300, revisit(), 1);
  const Verdict v = verifyLoop(s.candidate, s.query, s.T_B_C0, {});
  ASSERT_TRUE(v.accepted) << v.reason;
  EXPECT_EQ(v.reason, "accepted");
  EXPECT_GE(v.matches, 100);
  EXPECT_GE(v.inliers_pnp, 100);
  EXPECT_LT((v.T_candidate_query.translation() - s.T_candidate_query.translation()).norm(), 0.02);
  EXPECT_LT(v.T_candidate_query.quaternion().angularDistance(s.T_candidate_query.quaternion()), 0.005);
}

TEST(LoopVerification, WrongLandmarkPositionsFailPnpEvenWhenTheDescriptorsMatch) {
  Scene s = makeScene(120, 100, revisit(), 2);
  // The candidate's map is garbage (a wrong place with similar texture): 2D matches stay consistent
  // with a fundamental matrix only by chance, and no pose explains the 3D points.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (auto& p : s.candidate.p_B) p = Eigen::Vector3d(u(rng), u(rng), 5.0 + u(rng));
  const Verdict v = verifyLoop(s.candidate, s.query, s.T_B_C0, {});
  EXPECT_FALSE(v.accepted);
  EXPECT_EQ(v.reason, "few_pnp_inliers");
}

TEST(LoopVerification, UnrelatedDescriptorsGiveFewMatchesAndMismatchedPointsFewFundamentalInliers) {
  Scene s = makeScene(120, 100, revisit(), 4);
  Scene other = makeScene(120, 100, revisit(), 5);
  EXPECT_EQ(verifyLoop(s.candidate, other.query, s.T_B_C0, {}).reason, "few_matches");
  // Same descriptors, but each query keypoint moved to a random place: no epipolar geometry.
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (auto& n : s.query.normalized) n = Eigen::Vector2d(u(rng), u(rng));
  const Verdict v = verifyLoop(s.candidate, s.query, s.T_B_C0, {});
  EXPECT_GE(v.matches, 100);
  EXPECT_EQ(v.reason, "few_fundamental_inliers");
}

TEST(LoopVerification, AFarTurnIsImplausibleAndTheRatioTestDropsAmbiguousMatches) {
  const SE3 turned(Eigen::Quaterniond(Eigen::AngleAxisd(0.9, Eigen::Vector3d::UnitY())), Eigen::Vector3d(3.0, 0, 1.5));
  const Scene s = makeScene(900, 0, turned, 7);
  ASSERT_GT(s.candidate.p_B.size(), 60u);
  const Verdict v = verifyLoop(s.candidate, s.query, s.T_B_C0, {});
  EXPECT_EQ(v.reason, "implausible_pose");
  VerificationOptions loose;
  loose.max_rotation_rad = 1.2;
  EXPECT_TRUE(verifyLoop(s.candidate, s.query, s.T_B_C0, loose).accepted);
  // Two identical query descriptors per landmark: the ratio test keeps neither.
  Scene twins = makeScene(100, 0, revisit(), 8);
  const auto copy = twins.query;
  for (std::size_t i = 0; i < copy.normalized.size(); ++i) {
    twins.query.normalized.push_back(copy.normalized[i] + Eigen::Vector2d(0.01, 0.0));
    twins.query.descriptors.binary.push_back(copy.descriptors.binary[i]);
  }
  EXPECT_EQ(matchDescriptors(twins.candidate.descriptors, twins.query.descriptors, {}).size(), 0u);
}

TEST(LoopVerification, FloatDescriptorsMatchByCosine) {
  DescriptorSet a, b;
  a.dim = b.dim = 4;
  a.real = {1, 0, 0, 0, 0, 1, 0, 0};
  b.real = {0, 0.995f, 0.0998f, 0, 0, 0, 0, 1, 0.98f, 0.199f, 0, 0};
  const auto m = matchDescriptors(a, b, {});
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], std::make_pair(0, 2));
  EXPECT_EQ(m[1], std::make_pair(1, 0));
  DescriptorSet binary;
  binary.binary.push_back(Bits{});
  EXPECT_TRUE(matchDescriptors(a, binary, {}).empty()) << "different descriptor kinds never match";
}

/// The weighted refinement's covariance against Monte Carlo truth: landmarks whose depths are off by
/// sigma_d = k d^2 along the candidate's rays and keypoints with the modelled noise; the errors of
/// the refined pose, whitened by its covariance, must have the chi-square statistics of 6 DoF
/// (mean 6), and a query further from the candidate (where depth errors matter) must get a larger
/// translation covariance.
TEST(LoopVerification, RefinementCovarianceMatchesMonteCarloErrors) {
  VerificationOptions o;
  o.keypoint_sigma_px = 1.0;
  o.depth_sigma_per_m = 0.01;
  const double sigma_n = o.keypoint_sigma_px / 460.0;
  const auto run = [&](const SE3& T_candidate_query, int trials, double& mean_nees, double& trace_t) {
    const Scene truth = makeScene(80, 0, T_candidate_query, 21);
    const SE3 T_Cq_Bc = (truth.T_B_C0 * T_candidate_query).inverse();
    const SE3 T_C_B = truth.T_B_C0.inverse();
    std::mt19937_64 rng(22);
    std::normal_distribution<double> n(0.0, 1.0);
    mean_nees = 0.0;
    trace_t = 0.0;
    for (int trial = 0; trial < trials; ++trial) {
      std::vector<Eigen::Vector3d> p_B;
      std::vector<Eigen::Vector2d> observed;
      for (const Eigen::Vector3d& p : truth.candidate.p_B) {
        const Eigen::Vector3d p_C = T_C_B * p;
        const double d = p_C.norm();
        // Depth error along the candidate ray, the candidate keypoint's error across it.
        Eigen::Vector3d noisy_C = p_C * (1.0 + o.depth_sigma_per_m * d * n(rng));
        const Eigen::Vector2d shift(sigma_n * n(rng), sigma_n * n(rng));
        noisy_C = noisy_C.z() * Eigen::Vector3d(noisy_C.x() / noisy_C.z() + shift.x(), noisy_C.y() / noisy_C.z() + shift.y(), 1.0);
        p_B.push_back(truth.T_B_C0 * noisy_C);
        const Eigen::Vector3d x = T_Cq_Bc * p;
        observed.push_back(x.head<2>() / x.z() + sigma_n * Eigen::Vector2d(n(rng), n(rng)));
      }
      Eigen::Matrix<double, 6, 6> cov;
      const SE3 est = refinePnp(T_Cq_Bc, p_B, observed, truth.T_B_C0, o, cov);
      // Left perturbation: est = Exp(xi) truth.
      const SE3 D = est * T_Cq_Bc.inverse();
      Eigen::Matrix<double, 6, 1> xi;
      xi.tail<3>() = so3::log(D.quaternion());
      xi.head<3>() = D.translation();  // first order
      mean_nees += xi.dot(cov.ldlt().solve(xi)) / trials;
      trace_t += cov.topLeftCorner<3, 3>().trace() / trials;
    }
  };
  double nees_near = 0.0, trace_near = 0.0, nees_far = 0.0, trace_far = 0.0;
  run(SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY())), Eigen::Vector3d(0.05, 0.0, 0.05)), 200,
      nees_near, trace_near);
  run(SE3(revisit().quaternion(), 3.0 * revisit().translation()), 200, nees_far, trace_far);
  EXPECT_GT(nees_near, 3.0);
  EXPECT_LT(nees_near, 10.0);
  EXPECT_GT(nees_far, 3.0);
  EXPECT_LT(nees_far, 10.0);
  EXPECT_GT(trace_far, 2.0 * trace_near) << trace_near << " vs " << trace_far;
}

TEST(LoopVerification, AnAcceptedLoopCarriesACovarianceOfItsRelativePose) {
  const Scene s = makeScene(120, 300, revisit(), 1);
  const Verdict v = verifyLoop(s.candidate, s.query, s.T_B_C0, {});
  ASSERT_TRUE(v.accepted) << v.reason;
  EXPECT_TRUE(v.covariance.allFinite());
  EXPECT_TRUE(v.covariance.isApprox(v.covariance.transpose(), 1e-9));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(v.covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  // Its translation sigma is of the size of the actual error (half a pixel of noise, exact landmarks):
  // millimetres to a couple of centimetres, not metres.
  const double sigma_t = std::sqrt(v.covariance.topLeftCorner<3, 3>().trace() / 3.0);
  EXPECT_GT(sigma_t, 1e-4);
  EXPECT_LT(sigma_t, 0.05);
}

}  // namespace
}  // namespace dlvins::loop
