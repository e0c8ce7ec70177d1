// MAGSAC++ verifier on a synthetic two-view scene with a known relative pose: noisy inliers, gross
// outliers and points pushed off their epipolar lines, judged against the true essential matrix.
#include "dlvins/frontend/verify/magsac.h"

#include <chrono>
#include <iostream>
#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/core/virtual_focal.h"
#include "dlvins/frontend/verify/fm_ransac.h"

namespace dlvins::frontend {
namespace {

struct Scene {
  std::vector<Eigen::Vector3d> a, b;
  std::vector<int> kind;        ///< 0 inlier (noise only), 1 gross outlier, 2 off its line
  std::vector<double> true_px;  ///< symmetric epipolar distance under the true E [virtual px]
};

/// Symmetric (larger one-sided) epipolar distance of a pair under E (b^T E a = 0) [virtual px].
double symmetricEpipolarPx(const Eigen::Matrix3d& E, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d xa = a / a.z(), xb = b / b.z();
  const Eigen::Vector3d lb = E * xa, la = E.transpose() * xb;
  const double r = std::abs(xb.dot(lb));
  return kVirtualFocalPx * std::max(r / lb.head<2>().norm(), r / la.head<2>().norm());
}

/// n pairs, `outlier_share` gross outliers, `off_line` pairs moved 1.5-4 px across their line in b.
Scene makeScene(int n, double outlier_share, int off_line, unsigned seed, double noise_px = 0.3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_px / kVirtualFocalPx);
  const Eigen::Matrix3d R_BA = so3::exp(Eigen::Vector3d(0.03, -0.08, 0.02));
  const Eigen::Vector3d t_BA(0.35, 0.05, -0.1);
  const Eigen::Matrix3d E = so3::hat(t_BA) * R_BA;
  const auto onPlane = [](const Eigen::Vector3d& p) { return Eigen::Vector3d(p.x() / p.z(), p.y() / p.z(), 1.0); };
  Scene s;
  const int n_out = static_cast<int>(outlier_share * n);
  for (int k = 0; k < n; ++k) {
    Eigen::Vector3d p_A(4.0 * u(rng), 2.5 * u(rng), 6.5 + 3.5 * u(rng));  // 3-10 m ahead
    Eigen::Vector3d xa = onPlane(p_A), xb = onPlane(R_BA * p_A + t_BA);
    int kind = 0;
    if (k < n_out) {
      kind = 1;  // any direction in a 90-degree field of view
      xb = Eigen::Vector3d(0.6 * u(rng), 0.4 * u(rng), 1.0);
    } else if (k < n_out + off_line) {
      kind = 2;  // across the epipolar line in view b by 1.5-4 px
      const Eigen::Vector3d l = E * xa;
      const Eigen::Vector2d normal = l.head<2>().normalized();
      const double shift = (1.5 + 1.25 * (u(rng) + 1.0)) / kVirtualFocalPx * (u(rng) < 0 ? -1.0 : 1.0);
      xb.head<2>() += shift * normal;
    }
    xa.head<2>() += Eigen::Vector2d(noise(rng), noise(rng));
    xb.head<2>() += Eigen::Vector2d(noise(rng), noise(rng));
    s.a.push_back(xa.normalized());
    s.b.push_back(xb.normalized());
    s.kind.push_back(kind);
    s.true_px.push_back(symmetricEpipolarPx(E, s.a.back(), s.b.back()));
  }
  return s;
}

TEST(MagsacVerifier, KeepsNoisyInliersAndRejectsOutliersAndOffLinePairs) {
  VerifierOptions options;
  options.name = "magsac";
  const auto verifier = makeVerifier(options);
  ASSERT_TRUE(verifier);
  EXPECT_EQ(verifier->name(), "magsac");
  int in = 0, in_kept = 0, gross = 0, gross_rejected = 0, off = 0, off_rejected = 0, far = 0, far_kept = 0;
  FmRansacVerifier fm(VerifierOptions{});  // for context only: VINS-Fusion's verifier on the same pairs
  int fm_in_kept = 0, fm_out_rejected = 0, fm_off_rejected = 0;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const Scene s = makeScene(300, 0.3, 30, seed);
    const std::vector<bool> flags = verifier->inliers(s.a, s.b);
    ASSERT_EQ(flags.size(), s.a.size()) << "seed " << seed;
    const std::vector<bool> fm_flags = fm.inliers(s.a, s.b);
    ASSERT_EQ(fm_flags.size(), s.a.size());
    for (std::size_t k = 0; k < fm_flags.size(); ++k) {
      fm_in_kept += s.kind[k] == 0 && fm_flags[k];
      fm_out_rejected += s.kind[k] == 1 && !fm_flags[k];
      fm_off_rejected += s.kind[k] == 2 && !fm_flags[k];
    }
    for (std::size_t k = 0; k < flags.size(); ++k) {
      if (s.kind[k] == 0) {
        ++in;
        in_kept += flags[k];
      } else if (s.kind[k] == 1) {
        ++gross;
        gross_rejected += !flags[k];
      } else {
        ++off;
        off_rejected += !flags[k];
      }
      // Independent truth: every pair farther than 1 px from its true epipolar line.
      if (s.true_px[k] > 1.0) {
        ++far;
        far_kept += flags[k];
      }
    }
  }
  const double recall = static_cast<double>(in_kept) / in;
  const double rejection = static_cast<double>(gross_rejected) / gross;
  const double off_rejection = static_cast<double>(off_rejected) / off;
  std::cout << "[magsac] inlier recall " << recall << " (" << in_kept << "/" << in << "), gross outliers rejected "
            << rejection << " (" << gross_rejected << "/" << gross << "), 1.5-4 px off-line rejected " << off_rejection
            << " (" << off_rejected << "/" << off << "), pairs > 1 px off the true line kept " << far_kept << "/" << far
            << "; fm_ransac on the same pairs: recall " << static_cast<double>(fm_in_kept) / in << ", gross rejected "
            << static_cast<double>(fm_out_rejected) / gross << ", off-line rejected "
            << static_cast<double>(fm_off_rejected) / off << "\n";
  EXPECT_GE(recall, 0.90);
  EXPECT_GE(rejection, 0.98);
  EXPECT_GE(off_rejection, 0.97);
  EXPECT_LE(static_cast<double>(far_kept) / far, 0.05);
}

TEST(MagsacVerifier, TooFewOrMismatchedPairsAreLeftUndecided) {
  MagsacVerifier verifier(VerifierOptions{});
  const Scene s = makeScene(7, 0.0, 0, 3);
  EXPECT_TRUE(verifier.inliers(s.a, s.b).empty());
  const Scene t = makeScene(40, 0.0, 0, 4);
  std::vector<Eigen::Vector3d> shorter(t.b.begin(), t.b.end() - 1);
  EXPECT_TRUE(verifier.inliers(t.a, shorter).empty());
  EXPECT_TRUE(verifier.inliers({}, {}).empty());
}

TEST(MagsacVerifier, IsDeterministic) {
  const Scene s = makeScene(256, 0.3, 20, 7);
  MagsacVerifier first(VerifierOptions{}), second(VerifierOptions{});
  const std::vector<bool> f1 = first.inliers(s.a, s.b);
  ASSERT_FALSE(f1.empty());
  for (int run = 0; run < 5; ++run) EXPECT_EQ(first.inliers(s.a, s.b), f1) << "run " << run;
  EXPECT_EQ(second.inliers(s.a, s.b), f1);
}

TEST(MagsacVerifier, TimingOn256Pairs) {
  const Scene s = makeScene(256, 0.3, 0, 11);
  MagsacVerifier verifier(VerifierOptions{});
  constexpr int kCalls = 30;
  std::size_t kept = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kCalls; ++i) kept += verifier.inliers(s.a, s.b).size();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / kCalls;
  EXPECT_EQ(kept, 256u * kCalls);
  std::cout << "[magsac] " << ms << " ms per call on 256 pairs (30 % outliers)\n";
  RecordProperty("ms_per_call_256", std::to_string(ms));
}

TEST(MagsacVerifier, BadOptionsAreInputErrors) {
  VerifierOptions options;
  options.threshold_px = 0.0;
  EXPECT_THROW(MagsacVerifier{options}, InputError);
}

}  // namespace
}  // namespace dlvins::frontend
