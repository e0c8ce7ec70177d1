// Covariance weighting of the visual factors (issue 20): the propagation of pixel covariances to
// the normalized plane for every camera model against numeric differentiation of unproject; the
// whitened factors against numeric differentiation and their information; and, on a feature-level
// simulation whose keypoint noise is drawn from known anisotropic covariances (support/feature_sim.h),
// ATE with the true covariances vs isotropic weighting, and the online gain of mis-scaled ones.
#include "dlvins/estimator/covariance_weighting.h"

#include <cstdlib>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "dlvins/core/so3.h"
#include "dlvins/core/virtual_focal.h"
#include "dlvins/estimator/estimator.h"
#include "dlvins/estimator/factors/projection_core.h"
#include "dlvins/estimator/factors/projection_factor.h"
#include "dlvins/estimator/online_gain.h"
#include "dlvins/estimator/pose_manifold.h"
#include "dlvins/eval/alignment.h"
#include "support/factor_checks.h"
#include "support/feature_sim.h"

namespace dlvins::estimator {
namespace {

struct NamedModel {
  std::string name;
  std::unique_ptr<camera::CameraModel> model;
};

std::vector<NamedModel> models() {
  std::vector<NamedModel> out;
  // EuRoC cam0, TUM-VI's fisheye (KB4), an omnidirectional MEI camera.
  out.push_back({"pinhole-radtan", camera::makeCameraModel("pinhole-radtan", 752, 480,
                                                           {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907,
                                                            0.00019359, 1.76187114e-05})});
  out.push_back({"equidistant", camera::makeCameraModel("equidistant", 512, 512,
                                                        {190.97, 190.98, 254.93, 256.89, 0.00348239, 0.00071503,
                                                         -0.00205324, 0.00020294})});
  out.push_back(
      {"mei", camera::makeCameraModel("mei", 640, 480, {0.9, 700.0, 700.0, 320.0, 240.0, -0.2, 0.05, 0.001, -0.001})});
  return out;
}

Eigen::Vector2d planeOf(const camera::CameraModel& m, const Eigen::Vector2d& uv) {
  Eigen::Vector3d b;
  EXPECT_TRUE(m.unproject(uv, b));
  return b.head<2>() / b.z();
}

Eigen::Matrix2d randomCovariance(std::mt19937& rng, double major_px, double aspect) {
  const double angle = std::uniform_real_distribution<double>(0.0, M_PI)(rng);
  Eigen::Matrix2d R;
  R << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  return R * Eigen::Vector2d(major_px * major_px, major_px * major_px / (aspect * aspect)).asDiagonal() * R.transpose();
}

TEST(CovariancePropagation, MatchesNumericDifferentiationOfUnprojectForEveryModel) {
  std::mt19937 rng(4);
  CovarianceWeightingOptions o;
  o.covariance_weighting = true;
  o.covariance_min_eigenvalue_px2 = 1e-6;  // not active here
  for (const auto& [name, model] : models()) {
    std::uniform_real_distribution<double> ux(20.0, model->width() - 21.0), uy(20.0, model->height() - 21.0);
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Vector2d uv(ux(rng), uy(rng));
      Eigen::Vector2d xy;
      Eigen::Matrix2d J;
      ASSERT_TRUE(model->unprojectToPlane(uv, xy, &J)) << name;
      EXPECT_LT((xy - planeOf(*model, uv)).norm(), 1e-12) << name;
      // Central differences of the iterative unprojection itself (independent of project's Jacobian).
      Eigen::Matrix2d numeric;
      const double h = 1e-3;
      for (int a = 0; a < 2; ++a) {
        const Eigen::Vector2d d = h * Eigen::Vector2d::Unit(a);
        numeric.col(a) = (planeOf(*model, uv + d) - planeOf(*model, uv - d)) / (2.0 * h);
      }
      EXPECT_LT((J - numeric).norm(), 1e-5 * numeric.norm()) << name << " at " << uv.transpose();
      const Eigen::Matrix2d sigma_px = randomCovariance(rng, 1.5, 4.0);
      const auto sigma_n = normalizedCovariance(*model, uv, sigma_px, o);
      ASSERT_TRUE(sigma_n.has_value()) << name;
      const Eigen::Matrix2d expected = numeric * sigma_px * numeric.transpose();
      EXPECT_LT((*sigma_n - expected).norm(), 1e-5 * expected.norm()) << name;
    }
  }
}

TEST(CovariancePropagation, ClampFloorAndInvalidInput) {
  const auto cams = models();
  const auto& m = *cams[0].model;
  const Eigen::Vector2d uv(300.0, 200.0);
  Eigen::Vector2d xy;
  Eigen::Matrix2d J;
  ASSERT_TRUE(m.unprojectToPlane(uv, xy, &J));
  CovarianceWeightingOptions o;
  o.covariance_min_eigenvalue_px2 = 0.04;
  o.covariance_floor_px2 = 0.0;
  // Rank one along x: the zero eigenvalue is raised to the clamp.
  const Eigen::Matrix2d rank_one = Eigen::Vector2d(1.0, 0.0).asDiagonal();
  auto n = normalizedCovariance(m, uv, rank_one, o);
  ASSERT_TRUE(n.has_value());
  const Eigen::Matrix2d back = J.inverse() * *n * J.inverse().transpose();  // to pixels again
  EXPECT_NEAR(back(0, 0), 1.0, 1e-9);
  EXPECT_NEAR(back(1, 1), 0.04, 1e-9);
  EXPECT_NEAR(back(0, 1), 0.0, 1e-9);
  o.covariance_floor_px2 = 0.25;
  n = normalizedCovariance(m, uv, rank_one, o);
  ASSERT_TRUE(n.has_value());
  const Eigen::Matrix2d floored = J.inverse() * *n * J.inverse().transpose();
  EXPECT_NEAR(floored(0, 0), 1.25, 1e-9);
  EXPECT_NEAR(floored(1, 1), 0.29, 1e-9);
  // Not a covariance: isotropic fallback.
  Eigen::Matrix2d negative = Eigen::Vector2d(1.0, -0.5).asDiagonal();
  EXPECT_FALSE(normalizedCovariance(m, uv, negative, o).has_value());
  Eigen::Matrix2d nan = Eigen::Matrix2d::Identity();
  nan(0, 1) = std::nan("");
  EXPECT_FALSE(normalizedCovariance(m, uv, nan, o).has_value());
  Eigen::Matrix2d asymmetric = Eigen::Matrix2d::Identity();
  asymmetric(0, 1) = 0.3;
  EXPECT_FALSE(normalizedCovariance(m, uv, asymmetric, o).has_value());
}

TEST(CovarianceWeighting, SquareRootInformationIsTheCholeskyFactorOrTheIsotropicFallback) {
  std::mt19937 rng(8);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Matrix2d sigma = 1e-6 * randomCovariance(rng, 2.0, 1.0 + trial % 7);
    const double gain = 0.25 * (1 + trial % 5);
    const Eigen::Matrix2d S = sqrtInformation(sigma, gain, 300.0);
    EXPECT_LT((S.transpose() * S - gain * sigma.inverse()).norm(), 1e-9 * (gain * sigma.inverse()).norm());
    EXPECT_EQ(S(1, 0), 0.0) << "upper triangular (L^T)";
  }
  EXPECT_EQ(sqrtInformation(std::nullopt, 1.0, 300.0), 300.0 * Eigen::Matrix2d::Identity());
  const Eigen::Matrix2d indefinite = Eigen::Vector2d(1e-6, -1e-6).asDiagonal();
  EXPECT_EQ(sqrtInformation(indefinite, 1.0, 300.0), 300.0 * Eigen::Matrix2d::Identity());
  EXPECT_EQ(sqrtInformation(Eigen::Matrix2d::Identity() * 1e-6, 0.0, 300.0), 300.0 * Eigen::Matrix2d::Identity());
}

TEST(OnlineGain, PointStatisticRecoversTheCovarianceScaleByMonteCarlo) {
  // Points seen by 3-8 cameras on a 1 m arc, noise drawn from random anisotropic covariances;
  // the statistic gets them x4 (lambda should be 4), the point starts 5 cm off.
  std::mt19937 rng(12);
  std::normal_distribution<double> n(0.0, 1.0);
  double chi2 = 0.0, redundancy = 0.0;
  for (int point = 0; point < 400; ++point) {
    const Eigen::Vector3d p_W(0.5 * n(rng), 0.5 * n(rng), 5.0 + n(rng));
    PointObservations obs;
    const int views = 3 + point % 6;
    for (int k = 0; k < views; ++k) {
      const SE3 T_W_C(so3::expQuat(Eigen::Vector3d(0.05 * n(rng), 0.05 * n(rng), 0.05 * n(rng))),
                      Eigen::Vector3d(0.2 * k, 0.05 * n(rng), 0.0));
      const Eigen::Vector3d p_C = T_W_C.inverse() * p_W;
      const Eigen::Matrix2d sigma =
          randomCovariance(rng, 0.3 + 2.0 * std::abs(n(rng)), 1.0 + 5.0 * std::abs(n(rng))) / (460.0 * 460.0);
      const Eigen::Matrix2d L = sigma.llt().matrixL();
      obs.T_W_C.push_back(T_W_C);
      obs.xy.push_back(p_C.head<2>() / p_C.z() + L * Eigen::Vector2d(n(rng), n(rng)));
      obs.sigma_n.push_back(4.0 * sigma);
    }
    Eigen::Vector3d start = p_W + Eigen::Vector3d(0.05, -0.03, 0.04);
    const auto c = pointChi2(obs, start);
    ASSERT_TRUE(c.has_value());
    chi2 += *c;
    redundancy += 2.0 * views - 3.0;
  }
  CovarianceWeightingOptions o;
  o.covariance_gain_mode = "online";
  o.covariance_gain_smoothing = 1.0;
  OnlineGain gain(o);
  gain.update(chi2, redundancy);
  ASSERT_TRUE(gain.lastEstimate().has_value());
  EXPECT_NEAR(*gain.lastEstimate(), 4.0, 0.25);  // ~4300 degrees of freedom: 2 % standard error
  EXPECT_DOUBLE_EQ(gain.value(), *gain.lastEstimate());
  // Smoothed in the log domain: half-way (geometrically) with weight 0.5.
  o.covariance_gain_smoothing = 0.5;
  OnlineGain half(o);
  half.update(1.0, 400.0);  // lambda_hat 400: exp(0.5 log 1 + 0.5 log 400) = 20
  EXPECT_NEAR(half.value(), 20.0, 1e-9);
  o.covariance_gain_mode = "fixed";
  OnlineGain fixed(o);
  fixed.update(1.0, 400.0);
  EXPECT_DOUBLE_EQ(fixed.value(), 1.0) << "fixed mode keeps covariance_gain";
}

// --- factors -------------------------------------------------------------------------------

struct Scene {
  SE3 T_W_Bi, T_W_Bj, T_B_C0, T_B_C1;
  Eigen::Vector3d p_W;
};

Scene randomScene(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const auto vec = [&](double s) { return Eigen::Vector3d(s * n(rng), s * n(rng), s * n(rng)); };
  Scene s;
  s.T_B_C0 = SE3(so3::expQuat(Eigen::Vector3d(-1.5, 0.0, -1.5) + vec(0.05)), vec(0.05));
  s.T_B_C1 = s.T_B_C0 * SE3(so3::expQuat(vec(0.01)), Eigen::Vector3d(0.11, 0.0, 0.0) + vec(0.005));
  s.T_W_Bi = SE3(so3::expQuat(vec(0.5)), vec(1.0));
  s.T_W_Bj = s.T_W_Bi * SE3(so3::expQuat(vec(0.1)), vec(0.3));
  s.p_W = s.T_W_Bi * s.T_B_C0 * Eigen::Vector3d(0.5 * n(rng), 0.5 * n(rng), 4.5 + n(rng));
  return s;
}

PlaneObservation observe(const SE3& T_W_C, const Eigen::Vector3d& p_W, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  PlaneObservation o;
  const Eigen::Vector3d p_C = T_W_C.inverse() * p_W;
  o.point = p_C / p_C.z() + Eigen::Vector3d(0.003 * n(rng), 0.003 * n(rng), 0.0);  // off the geometry
  o.velocity = Eigen::Vector2d(0.2 * n(rng), 0.2 * n(rng));
  o.td = 0.001 * n(rng);
  return o;
}

TEST(CovarianceWeighting, WhitenedFactorsMatchNumericDifferentiationAndTheirInformation) {
  std::mt19937 rng(21);
  PoseManifold pose;
  using testing::setPose;
  for (int trial = 0; trial < 15; ++trial) {
    const Scene s = randomScene(rng);
    const PlaneObservation oi = observe(s.T_W_Bi * s.T_B_C0, s.p_W, rng);
    const PlaneObservation oj = observe(s.T_W_Bj * s.T_B_C0, s.p_W, rng);
    const PlaneObservation o1i = observe(s.T_W_Bi * s.T_B_C1, s.p_W, rng);
    const PlaneObservation o1j = observe(s.T_W_Bj * s.T_B_C1, s.p_W, rng);
    const Eigen::Matrix2d sigma = randomCovariance(rng, 1.5, 5.0) / (460.0 * 460.0);
    const double gain = 0.5 + trial % 4;
    const Eigen::Matrix2d S = sqrtInformation(sigma, gain, 1.0);
    const Eigen::Matrix2d info = gain * sigma.inverse();
    double pi[7], pj[7], e0[7], e1[7];
    setPose(pi, s.T_W_Bi);
    setPose(pj, s.T_W_Bj);
    setPose(e0, s.T_B_C0);
    setPose(e1, s.T_B_C1);
    double inv_depth = 0.95 / ((s.T_W_Bi * s.T_B_C0).inverse() * s.p_W).z(), td = 0.003;
    const std::string label = "trial " + std::to_string(trial);
    // Each factor: the weighted residual's squared norm is the Mahalanobis norm of the isotropic
    // (sqrt_info 1) residual under the information, and its Jacobians match numeric ones.
    const auto check = [&](const ceres::CostFunction& weighted, const ceres::CostFunction& raw,
                           const std::vector<const ceres::Manifold*>& manifolds, const double* const* params,
                           const std::string& what) {
      Eigen::Vector2d rw, rr;
      ASSERT_TRUE(weighted.Evaluate(params, rw.data(), nullptr));
      ASSERT_TRUE(raw.Evaluate(params, rr.data(), nullptr));
      EXPECT_NEAR(rw.squaredNorm(), rr.dot(info * rr), 1e-9 * rw.squaredNorm()) << what << " " << label;
      // Rows of S mix the two raw rows (anisotropic S): finite-difference errors scale with |S|,
      // not with the (partly cancelling) entries.
      testing::expectJacobiansMatch(weighted, manifolds, params, 1e-6, 1e-6 * S.norm(), what + " " + label);
    };
    {
      const double* params[] = {pi, pj, e0, &inv_depth, &td};
      check(ProjectionFactor(oi, oj, S), ProjectionFactor(oi, oj, 1.0), {&pose, &pose, &pose, nullptr, nullptr}, params,
            "temporal");
    }
    {
      const double* params[] = {pi, pj, e0, e1, &inv_depth, &td};
      check(StereoProjectionFactor(oi, o1j, S), StereoProjectionFactor(oi, o1j, 1.0),
            {&pose, &pose, &pose, &pose, nullptr, nullptr}, params, "stereo");
    }
    {
      const double* params[] = {e0, e1, &inv_depth, &td};
      check(SameFrameStereoFactor(oi, o1i, S), SameFrameStereoFactor(oi, o1i, 1.0), {&pose, &pose, nullptr, nullptr},
            params, "same-frame stereo");
    }
  }
}

TEST(CovarianceWeighting, AnchorJacobianMatchesNumericDifferentiationOfTheResidual) {
  // The anchor's noise enters every residual of its landmark through this 2x2 map.
  std::mt19937 rng(33);
  using testing::setPose;
  for (int trial = 0; trial < 15; ++trial) {
    const Scene s = randomScene(rng);
    PlaneObservation oi = observe(s.T_W_Bi * s.T_B_C0, s.p_W, rng);
    const PlaneObservation oj = observe(s.T_W_Bj * s.T_B_C1, s.p_W, rng);
    oi.velocity.setZero();  // the map leaves out the time-offset shift
    double pi[7], pj[7], e0[7], e1[7];
    setPose(pi, s.T_W_Bi);
    setPose(pj, s.T_W_Bj);
    setPose(e0, s.T_B_C0);
    setPose(e1, s.T_B_C1);
    double inv_depth = 1.0 / ((s.T_W_Bi * s.T_B_C0).inverse() * s.p_W).z(), td = 0.0;
    const double* params[] = {pi, pj, e0, e1, &inv_depth, &td};
    const auto residual = [&](const Eigen::Vector2d& d) {
      PlaneObservation moved = oi;
      moved.point.head<2>() += d;
      Eigen::Vector2d r;
      EXPECT_TRUE(StereoProjectionFactor(moved, oj, 1.0).Evaluate(params, r.data(), nullptr));
      return r;
    };
    Eigen::Matrix2d numeric;
    const double h = 1e-6;
    for (int a = 0; a < 2; ++a)
      numeric.col(a) = (residual(h * Eigen::Vector2d::Unit(a)) - residual(-h * Eigen::Vector2d::Unit(a))) / (2 * h);
    const Eigen::Matrix2d A = detail::anchorJacobian(detail::readPose(pi), detail::readPose(pj), detail::readPose(e0),
                                                     detail::readPose(e1), inv_depth, oi);
    EXPECT_LT((A - numeric).norm(), 1e-6 * numeric.norm()) << "trial " << trial;
  }
}

// --- the feature-level simulation -------------------------------------------------------------

struct RunResult {
  double ate_m = -1.0;  ///< RMSE after position + yaw alignment
  std::size_t states = 0;
  int resets = 0;
  double final_gain = 0.0;
  std::string failure;  ///< the last reset's reason
};

RunResult runSim(const testing::FeatureSimOptions& so, const EstimatorOptions& eo) {
  testing::FeatureSimulation sim(so);
  Estimator est(sim.cameras(), ImuNoise{}, eo);
  std::vector<StateEstimate> states;
  Timestamp fed = 0;
  const auto times = sim.frameTimes();
  for (std::size_t k = 0; k < times.size(); ++k) {
    for (const auto& m : sim.imu(fed, times[k])) est.addImu(m);
    fed = times[k];
    if (auto s = est.addFrame(sim.track(times[k], k))) states.push_back(*s);
  }
  RunResult r;
  r.states = states.size();
  r.resets = est.resets();
  r.failure = est.lastFailure();
  r.final_gain = est.lastMetrics().covariance_gain;
  if (states.size() < 10) return r;
  Eigen::Matrix3Xd e(3, static_cast<long>(states.size())), g(3, static_cast<long>(states.size()));
  for (std::size_t k = 0; k < states.size(); ++k) {
    e.col(static_cast<long>(k)) = states[k].T_odom_B.translation();
    g.col(static_cast<long>(k)) = sim.truth(states[k].t_ns).translation();
  }
  const auto a = eval::align(eval::AlignMode::PosYaw, e, g);
  if (!a) return r;
  double sq = 0.0;
  for (long k = 0; k < e.cols(); ++k) sq += (a->apply(Eigen::Vector3d(e.col(k))) - g.col(k)).squaredNorm();
  r.ate_m = std::sqrt(sq / static_cast<double>(e.cols()));
  return r;
}

EstimatorOptions simOptions(const testing::FeatureSimulation& sim) {
  EstimatorOptions o;
  o.max_solver_time_s = 0.0;  // repeatable solves
  // The isotropic weighting at its best: the noise's RMS sigma (EuRoC's focal ~ the virtual one).
  o.pixel_sigma = sim.rmsSigmaPx() * kVirtualFocalPx / 458.0;
  return o;
}

testing::FeatureSimOptions simSetup(std::uint64_t seed) {
  testing::FeatureSimOptions so;
  so.seed = seed;
  so.duration_s = 15.0;
  return so;
}

class CovarianceWeightingSeeds : public ::testing::TestWithParam<std::uint64_t> {};

// One test per seed (each ~10 s here): the brief's "on every seed" is the three of them passing.
TEST_P(CovarianceWeightingSeeds, TrueCovariancesBeatIsotropicWeighting) {
  const bool ablation = std::getenv("DLVINS_COV_ABLATION") != nullptr;
  const std::uint64_t seed = GetParam();
  const auto so = simSetup(seed);
  EstimatorOptions iso = simOptions(testing::FeatureSimulation(so));
  const RunResult a = runSim(so, iso);
  EstimatorOptions w = iso;
  w.covariance.covariance_weighting = true;
  const RunResult b = runSim(so, w);
  std::printf("seed %llu: ATE isotropic %.4f m (%zu states, %d resets), weighted gain 1 %.4f m (%zu, %d)\n",
              static_cast<unsigned long long>(seed), a.ate_m, a.states, a.resets, b.ate_m, b.states, b.resets);
  ::testing::Test::RecordProperty("ate_iso_seed" + std::to_string(seed), std::to_string(a.ate_m));
  ::testing::Test::RecordProperty("ate_cov_seed" + std::to_string(seed), std::to_string(b.ate_m));
  ASSERT_GT(a.ate_m, 0.0);
  ASSERT_GT(b.ate_m, 0.0);
  if (a.resets + b.resets > 0)
    std::printf("  last reset: isotropic '%s', weighted '%s'\n", a.failure.c_str(), b.failure.c_str());
  EXPECT_LE(b.resets, a.resets) << "weighting must not add resets: " << b.failure;
  EXPECT_LT(b.ate_m, a.ate_m) << "seed " << seed;
  if (!ablation) return;
  for (double gain : {0.25, 4.0}) {
    EstimatorOptions g = w;
    g.covariance.covariance_gain = gain;
    const RunResult c = runSim(so, g);
    std::printf("seed %llu: ATE gain %.2f %.4f m (%d resets)\n", static_cast<unsigned long long>(seed), gain, c.ate_m,
                c.resets);
  }
  EstimatorOptions on = w;
  on.covariance.covariance_gain_mode = "online";
  const RunResult c = runSim(so, on);
  std::printf("seed %llu: ATE online %.4f m (final lambda %.3f, %d resets)\n", static_cast<unsigned long long>(seed),
              c.ate_m, c.final_gain, c.resets);
  std::fflush(stdout);
}

INSTANTIATE_TEST_SUITE_P(Seeds, CovarianceWeightingSeeds, ::testing::Values(1u, 2u, 3u));

// The ablation's other figures (not asserted; DLVINS_COV_ABLATION=1): mono, and the online gain
// from covariances claimed 4x too small.
TEST(CovarianceWeightingSim, AblationMonoAndTooSmallCovariances) {
  if (std::getenv("DLVINS_COV_ABLATION") == nullptr) GTEST_SKIP() << "set DLVINS_COV_ABLATION=1 for the ablation";
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    auto so = simSetup(seed);
    so.stereo = false;
    EstimatorOptions iso = simOptions(testing::FeatureSimulation(so));
    EstimatorOptions w = iso;
    w.covariance.covariance_weighting = true;
    std::printf("mono seed %llu: isotropic %.4f m", static_cast<unsigned long long>(seed), runSim(so, iso).ate_m);
    for (double gain : {0.25, 1.0, 4.0}) {
      w.covariance.covariance_gain = gain;
      const RunResult r = runSim(so, w);
      std::printf(", gain %.2f %.4f m (%d resets)", gain, r.ate_m, r.resets);
    }
    w.covariance.covariance_gain = 1.0;
    w.covariance.covariance_gain_mode = "online";
    const RunResult r = runSim(so, w);
    std::printf(", online %.4f m (lambda %.3f, %d resets)\n", r.ate_m, r.final_gain, r.resets);
    auto small = simSetup(seed);
    small.given_covariance_scale = 0.25;
    EstimatorOptions o = w;
    const RunResult s = runSim(small, o);
    std::printf("stereo seed %llu, covariances x0.25: online lambda %.3f (expected 0.25), ATE %.4f m\n",
                static_cast<unsigned long long>(seed), s.final_gain, s.ate_m);
    std::fflush(stdout);
  }
}

TEST(CovarianceWeightingSim, OnlineGainRecoversMisScaledCovariances) {
  auto so = simSetup(5);
  so.given_covariance_scale = 4.0;  // the front-end claims 4x the true covariance: lambda should be 4
  EstimatorOptions o = simOptions(testing::FeatureSimulation(so));
  o.covariance.covariance_weighting = true;
  o.covariance.covariance_gain_mode = "online";
  const RunResult r = runSim(so, o);
  std::printf("online gain with x4 covariances: lambda %.3f, ATE %.4f m\n", r.final_gain, r.ate_m);
  ::testing::Test::RecordProperty("online_gain_x4", std::to_string(r.final_gain));
  ASSERT_GT(r.states, 100u);
  EXPECT_NEAR(r.final_gain, 4.0, 0.8);
}

}  // namespace
}  // namespace dlvins::estimator
