// The 4-DoF pose graph: the residual and its Jacobians (numeric differentiation), drift recovery on a
// simulated two-lap circle with known truth, false loops (rejected, result unchanged), segments joined
// by loops, and bad use.
#include "dlvins/loop/pose_graph/pose_graph.h"

#include "dlvins/loop/loop_closer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <ceres/manifold.h>
#include <gtest/gtest.h>

#include "dlvins/config/aggregate_fields.h"
#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/loop/pose_graph/four_dof_factor.h"
#include "dlvins/loop/pose_graph/four_dof_init.h"
#include "support/factor_checks.h"

namespace dlvins::loop {
namespace {

Eigen::Matrix3d ypr(double yaw, double pitch, double roll) {
  return rotationZ(yaw) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix() *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

std::array<double, 4> node(const SE3& T) {
  return {T.translation().x(), T.translation().y(), T.translation().z(), yawOf(T.rotation())};
}

Eigen::Matrix3d tilt(const SE3& T) { return rotationZ(-yawOf(T.rotation())) * T.rotation(); }

Eigen::Vector4d residual(const FourDofFactor& f, const std::array<double, 4>& a, const std::array<double, 4>& b) {
  const double* params[] = {a.data(), b.data()};
  Eigen::Vector4d r;
  EXPECT_TRUE(f.Evaluate(params, r.data(), nullptr));
  return r;
}

TEST(FourDofFactor, JacobiansMatchNumericDifferentiation) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const ceres::EuclideanManifold<4> euclidean;
  for (int trial = 0; trial < 20; ++trial) {
    const SE3 Ti(ypr(3.0 * u(rng), 0.3 * u(rng), 0.3 * u(rng)), Eigen::Vector3d(u(rng), u(rng), u(rng)) * 5.0);
    const SE3 Tij(ypr(2.0 * u(rng), 0.1 * u(rng), 0.1 * u(rng)), Eigen::Vector3d(u(rng), u(rng), u(rng)) * 3.0);
    const FourDofFactor f(fourDofMeasurement(Ti.rotation(), Tij), tilt(Ti), 0.05, 0.01);
    // Evaluate away from the measurement (and away from the yaw wrap at +-pi).
    auto a = node(Ti), b = node(Ti * Tij);
    for (double& v : a) v += 0.2 * u(rng);
    for (double& v : b) v += 0.2 * u(rng);
    const double* params[] = {a.data(), b.data()};
    dlvins::testing::expectJacobiansMatch(f, {&euclidean, &euclidean}, params, 1e-6, 1e-8,
                                          "four_dof trial " + std::to_string(trial));
  }
}

TEST(FourDofFactor, FullInformationJacobiansMatchNumericDifferentiation) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const ceres::EuclideanManifold<4> euclidean;
  for (int trial = 0; trial < 20; ++trial) {
    const SE3 Ti(ypr(3.0 * u(rng), 0.3 * u(rng), 0.3 * u(rng)), Eigen::Vector3d(u(rng), u(rng), u(rng)) * 5.0);
    const SE3 Tij(ypr(2.0 * u(rng), 0.1 * u(rng), 0.1 * u(rng)), Eigen::Vector3d(u(rng), u(rng), u(rng)) * 3.0);
    Eigen::Matrix4d A = Eigen::Matrix4d::Random();
    const Eigen::Matrix4d cov = 1e-3 * (A * A.transpose() + 0.1 * Eigen::Matrix4d::Identity());
    const FourDofFactor f(fourDofMeasurement(Ti.rotation(), Tij), tilt(Ti), sqrtInformationOf(cov));
    auto a = node(Ti), b = node(Ti * Tij);
    for (double& v : a) v += 0.2 * u(rng);
    for (double& v : b) v += 0.2 * u(rng);
    const double* params[] = {a.data(), b.data()};
    dlvins::testing::expectJacobiansMatch(f, {&euclidean, &euclidean}, params, 1e-6, 1e-7,
                                          "four_dof full information trial " + std::to_string(trial));
  }
}

TEST(FourDofFactor, SqrtInformationWhitensByTheCovariance) {
  // |S e|^2 = e^T C^-1 e for any error e, and the isotropic constructor is S = diag(1/sigma).
  Eigen::Matrix4d A;
  A << 2, 0.3, 0, 0.1, 0.3, 1, 0.2, 0, 0, 0.2, 3, -0.4, 0.1, 0, -0.4, 0.5;
  const Eigen::Matrix4d C = 1e-4 * A * A.transpose();
  const Eigen::Matrix4d S = sqrtInformationOf(C);
  for (int k = 0; k < 5; ++k) {
    const Eigen::Vector4d e = Eigen::Vector4d::Random();
    EXPECT_NEAR((S * e).squaredNorm(), e.dot(C.ldlt().solve(e)), 1e-6 * e.dot(C.ldlt().solve(e)));
  }
  const SE3 Ti(ypr(0.3, 0.1, 0.0), Eigen::Vector3d(1, 2, 3));
  const FourDofFactor f(fourDofMeasurement(Ti.rotation(), SE3()), tilt(Ti), 0.05, 0.01);
  EXPECT_TRUE(f.sqrtInformation().isApprox(Eigen::Vector4d(20, 20, 20, 100).asDiagonal().toDenseMatrix(), 1e-12));
}

TEST(FourDofFactor, ZeroAtTheMeasurementInvariantUnder4DofAndWhitened) {
  const SE3 Ti(ypr(0.7, 0.2, -0.15), Eigen::Vector3d(1.0, -2.0, 0.5));
  const SE3 Tj(ypr(-2.9, -0.1, 0.25), Eigen::Vector3d(4.0, 1.0, -0.3));
  const double st = 0.05, sy = 0.01;
  const FourDofFactor f(fourDofMeasurement(Ti.rotation(), Ti.inverse() * Tj), tilt(Ti), st, sy);
  EXPECT_LT(residual(f, node(Ti), node(Tj)).norm(), 1e-10);
  // A common yaw + translation of both poses (the gauge) leaves it zero.
  const SE3 G(rotationZ(2.5), Eigen::Vector3d(-7.0, 3.0, 1.0));
  EXPECT_LT(residual(f, node(G * Ti), node(G * Tj)).norm(), 1e-10);
  // A yaw of j by e: r_yaw = e / sigma_yaw, translation untouched; across the +-pi wrap too.
  auto b = node(Tj);
  b[3] += 0.003;
  Eigen::Vector4d r = residual(f, node(Ti), b);
  EXPECT_NEAR(r(3), 0.003 / sy, 1e-9);
  EXPECT_LT(r.head<3>().norm(), 1e-10);
  b[3] = b[3] - 0.003 + 2.0 * std::numbers::pi - 0.004;
  EXPECT_NEAR(residual(f, node(Ti), b)(3), -0.004 / sy, 1e-9);
  // Moving j by d in the world: r_t = R_i^T d / sigma_t (i's odometry tilt is used).
  const Eigen::Vector3d d(0.01, -0.02, 0.03);
  b = node(Tj);
  for (int k = 0; k < 3; ++k) b[static_cast<std::size_t>(k)] += d(k);
  r = residual(f, node(Ti), b);
  EXPECT_TRUE(r.head<3>().isApprox(Ti.rotation().transpose() * d / st, 1e-9)) << r.transpose();
  EXPECT_NEAR(r(3), 0.0, 1e-12);
}

TEST(FourDofFactor, Helpers) {
  EXPECT_NEAR(wrapAngle(3.0 * std::numbers::pi + 0.1), -std::numbers::pi + 0.1, 1e-12);
  EXPECT_NEAR(wrapAngle(-0.2), -0.2, 1e-15);
  EXPECT_NEAR(yawOf(rotationZ(1.2)), 1.2, 1e-12);
  EXPECT_NEAR(yawOf(rotationZ(0.5) * ypr(2.9, 0.1, 0.2)), wrapAngle(0.5 + yawOf(ypr(2.9, 0.1, 0.2))), 1e-12);
  // A body whose x axis points up (EuRoC's IMU): a small tilt of the body changes the yaw by no
  // more than the tilt (ZYX Euler yaw would swing by tens of degrees here).
  const Eigen::Matrix3d x_up = Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (const double heading : {-2.5, 0.0, 1.0, 3.0}) {
    const Eigen::Matrix3d R = rotationZ(heading) * x_up;
    EXPECT_NEAR(yawOf(R), heading, 1e-12);
    for (const Eigen::Vector3d axis : {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()}) {
      const Eigen::Matrix3d tilted = R * Eigen::AngleAxisd(0.1, axis).toRotationMatrix();
      EXPECT_LT(std::abs(wrapAngle(yawOf(tilted) - heading)), 0.1 + 1e-9) << heading << " " << axis.transpose();
    }
  }
}

TEST(FourDofInitializer, ConsistentMeasurementsAreRecoveredExactly) {
  // Ten poses (random tilt, yaws across +-pi), a chain plus two loops, all measured exactly; node 0
  // fixed at its truth and the others started far off: the yaw and position solves land on the truth.
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<SE3> truth;
  for (int k = 0; k < 10; ++k)
    truth.emplace_back(ypr(3.1 * u(rng), 0.2 * u(rng), 0.2 * u(rng)), Eigen::Vector3d(u(rng), u(rng), u(rng)) * 4.0);
  std::vector<std::array<double, 4>> x;
  std::vector<Eigen::Matrix3d> tilts;
  for (const SE3& T : truth) {
    tilts.push_back(tilt(T));
    x.push_back(node(T));
  }
  for (std::size_t k = 1; k < x.size(); ++k)
    for (double& v : x[k]) v += 0.5 * u(rng);
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (std::size_t k = 1; k < 10; ++k) pairs.emplace_back(k - 1, k);
  pairs.emplace_back(2, 9);
  pairs.emplace_back(0, 6);
  std::vector<FourDofMeasurement> z;
  for (const auto& [i, j] : pairs) z.push_back(fourDofMeasurement(truth[i].rotation(), truth[i].inverse() * truth[j]));
  std::vector<InitNode> nodes;
  for (std::size_t k = 0; k < x.size(); ++k) nodes.push_back({&x[k], &tilts[k], k == 0});
  std::vector<InitEdge> edges;
  for (std::size_t e = 0; e < pairs.size(); ++e) edges.push_back({pairs[e].first, pairs[e].second, &z[e], 10.0, 50.0});
  FourDofInitializer init;
  ASSERT_TRUE(init.run(nodes, edges));
  for (std::size_t k = 0; k < x.size(); ++k) {
    const std::array<double, 4> want = node(truth[k]);
    for (std::size_t c = 0; c < 3; ++c) EXPECT_NEAR(x[k][c], want[c], 1e-9) << k;
    EXPECT_NEAR(wrapAngle(x[k][3] - want[3]), 0.0, 1e-9) << k;
  }
}

/// Truth on a circle (radius 10 m, 100 keyframes per lap, the second lap 0.3 m wider and 0.2 m higher,
/// z and roll/pitch oscillating) and odometry with yaw drift and scale drift accumulated step by step.
struct Chain {
  std::vector<SE3> truth, odom;
};

SE3 truePose(int k) {
  const double theta = 2.0 * std::numbers::pi * k / 100.0;
  const double lap = k / 100;
  const double radius = 10.0 + 0.3 * lap;
  const Eigen::Vector3d p(radius * std::cos(theta), radius * std::sin(theta), 0.2 * lap + 0.5 * std::sin(3.0 * theta));
  return {ypr(theta + std::numbers::pi / 2, 0.04 * std::cos(5.0 * theta), 0.05 * std::sin(2.0 * theta)), p};
}

/// Odometry of truth[first..last]: starts at `start`, each step's yaw off by `yaw_drift` [rad], its
/// translation scaled by 1 + scale_drift and climbing by z_drift [m], plus small noise.
std::vector<SE3> odometry(const std::vector<SE3>& truth, std::size_t first, std::size_t last, const SE3& start,
                          double yaw_drift, double scale_drift, double z_drift, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 0.002);
  std::vector<SE3> odom{start};
  double drift_yaw = yawOf(start.rotation()) - yawOf(truth[first].rotation());
  for (std::size_t k = first + 1; k <= last; ++k) {
    const Eigen::Vector3d step =
        truth[k - 1].rotation().transpose() * (truth[k].translation() - truth[k - 1].translation());
    const Eigen::Vector3d t =
        odom.back().translation() +
        odom.back().rotation() * ((1.0 + scale_drift) * step + Eigen::Vector3d(n(rng), n(rng), n(rng))) +
        Eigen::Vector3d(0.0, 0.0, z_drift);
    drift_yaw += yaw_drift;
    odom.emplace_back(Eigen::Matrix3d(rotationZ(drift_yaw) * truth[k].rotation()), t);
  }
  return odom;
}

Chain twoLaps(std::mt19937& rng) {
  Chain c;
  for (int k = 0; k < 200; ++k) c.truth.push_back(truePose(k));
  c.odom = odometry(c.truth, 0, 199, c.truth[0], 0.001, 0.003, 0.003, rng);
  return c;
}

/// The true pose of `q` in `m`'s body frame with PnP-like noise (1 cm, 2 mrad).
SE3 trueLoop(const Chain& c, int m, int q, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const SE3 T = c.truth[static_cast<std::size_t>(m)].inverse() * c.truth[static_cast<std::size_t>(q)];
  return T * SE3(so3::expQuat(0.002 * Eigen::Vector3d(n(rng), n(rng), n(rng))),
                 0.01 * Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

const std::vector<int> kRevisits = {100, 110, 120, 130, 140, 150, 160, 170, 180, 190, 199};

/// The graph's sequential sigmas for this odometry: it drifts far more than a VIO (2 % in position,
/// 0.1 rad of yaw per lap, systematically), and the sigmas say so.
PoseGraphOptions driftingOdometry() {
  PoseGraphOptions o;
  o.sequential_sigma_m_per_m = 0.05;
  o.sequential_sigma_yaw_rad_per_m = 0.02;
  return o;
}

PoseGraph graphOf(const Chain& c) {
  PoseGraph g(driftingOdometry());
  for (std::size_t k = 0; k < c.odom.size(); ++k) g.addKeyframe(1000 + 10 * k, c.odom[k]);
  return g;
}

std::uint64_t id(int k) { return 1000 + 10 * static_cast<std::uint64_t>(k); }

void addTrueLoops(PoseGraph& g, const Chain& c, std::mt19937& rng) {
  for (const int q : kRevisits) g.addLoop(id(q - 100), id(q), trueLoop(c, q - 100, q, rng));
}

double rmsPositionError(const std::vector<SE3>& poses, const std::vector<SE3>& truth) {
  double sum = 0.0;
  for (std::size_t k = 0; k < poses.size(); ++k) sum += (poses[k].translation() - truth[k].translation()).squaredNorm();
  return std::sqrt(sum / static_cast<double>(poses.size()));
}

std::vector<SE3> poses(const PoseGraph& g) {
  std::vector<SE3> out;
  for (std::size_t k = 0; k < g.size(); ++k) out.push_back(g.pose(id(static_cast<int>(k))));
  return out;
}

double maxPositionDifference(const std::vector<SE3>& a, const std::vector<SE3>& b) {
  double worst = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) worst = std::max(worst, (a[k].translation() - b[k].translation()).norm());
  return worst;
}

TEST(PoseGraph, WithoutLoopsTheGraphIsTheOdometry) {
  std::mt19937 rng(1);
  const Chain c = twoLaps(rng);
  PoseGraph g = graphOf(c);
  EXPECT_TRUE(g.drift().matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  const PoseGraphSummary s = g.optimize();
  EXPECT_EQ(s.loops_active, 0);
  EXPECT_LT(maxPositionDifference(poses(g), c.odom), 1e-6);
  EXPECT_TRUE(g.drift().matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-9));
}

TEST(PoseGraph, RecoversKnownDriftOnTwoLaps) {
  std::mt19937 rng(2);
  const Chain c = twoLaps(rng);
  PoseGraph g = graphOf(c);
  addTrueLoops(g, c, rng);
  const PoseGraphSummary s = g.optimize();
  EXPECT_TRUE(s.converged);
  EXPECT_EQ(s.loops_active, static_cast<int>(kRevisits.size()));
  EXPECT_EQ(s.loops_rejected, 0);
  const std::vector<SE3> corrected = poses(g);
  const double odom_error = rmsPositionError(c.odom, c.truth);
  const double error = rmsPositionError(corrected, c.truth);
  EXPECT_GT(odom_error, 1.0);  // the drift is real: metres
  EXPECT_LT(error, 0.1 * odom_error) << "odometry " << odom_error << " m, corrected " << error << " m";
  // Yaw and tilt: the tilt is the odometry's (the truth's here), the yaw recovered.
  for (std::size_t k = 0; k < corrected.size(); ++k) {
    const Eigen::Matrix3d dR = corrected[k].rotation().transpose() * c.truth[k].rotation();
    EXPECT_LT(so3::log(dR).norm(), 0.02) << "keyframe " << k;
  }
  // drift() maps the newest odometry pose onto the corrected one, with a yaw-only rotation.
  const SE3 D = g.drift();
  EXPECT_NEAR(D.rotation()(2, 2), 1.0, 1e-12);
  const SE3 newest = D * c.odom.back();
  EXPECT_LT((newest.translation() - corrected.back().translation()).norm(), 1e-9);
  EXPECT_LT(so3::log(Eigen::Matrix3d(newest.rotation().transpose() * corrected.back().rotation())).norm(), 1e-9);
  const double odom_last = (c.odom.back().translation() - c.truth.back().translation()).norm();
  EXPECT_LT((newest.translation() - c.truth.back().translation()).norm(), 0.1 * odom_last);
}

/// Recovery with and without the false loops `false_loops` (m, q, T_match_query): both graphs see the
/// same true loops.
struct Comparison {
  std::vector<SE3> clean, dirty;
  std::vector<LoopState> states;
  PoseGraphSummary summary;
};

Comparison withFalseLoops(const std::vector<std::tuple<int, int, SE3>>& false_loops, bool true_loops) {
  std::mt19937 rng(3);
  const Chain c = twoLaps(rng);
  PoseGraph clean = graphOf(c), dirty = graphOf(c);
  if (true_loops) {
    std::mt19937 a(4), b(4);
    addTrueLoops(clean, c, a);
    addTrueLoops(dirty, c, b);
  }
  Comparison out;
  std::vector<std::size_t> ids;
  for (const auto& [m, q, T] : false_loops) ids.push_back(dirty.addLoop(id(m), id(q), T));
  clean.optimize();
  out.summary = dirty.optimize();
  out.clean = poses(clean);
  out.dirty = poses(dirty);
  for (const std::size_t i : ids) out.states.push_back(dirty.loopState(i));
  if (true_loops) {
    EXPECT_LT(rmsPositionError(out.clean, c.truth), 0.1 * rmsPositionError(c.odom, c.truth));
  }
  return out;
}

TEST(PoseGraph, GrossFalseLoopAmongTrueOnesIsRejected) {
  // Keyframes 30 and 160 lie 16 m apart; the false loop says 0.5 m (a look-alike place).
  const SE3 wrong(rotationZ(0.1), Eigen::Vector3d(0.5, 0.2, 0.0));
  const Comparison r = withFalseLoops({{30, 160, wrong}}, true);
  ASSERT_EQ(r.states.size(), 1u);
  EXPECT_EQ(r.states[0], LoopState::OdometryGate);
  EXPECT_EQ(r.summary.loops_rejected, 1);
  EXPECT_LT(maxPositionDifference(r.dirty, r.clean), 1e-6);
}

TEST(PoseGraph, FalseLoopWithinDriftIsCaughtByTheConsistencyCheck) {
  // Keyframes 50 and 150 are a true revisit (0.3 m apart), but this loop puts 150 2.5 m to the side and
  // turned by 0.25 rad: within what drift could explain (the gate passes it), contradicted by the true loops.
  std::mt19937 rng(3);
  const Chain c = twoLaps(rng);
  const SE3 wrong = c.truth[50].inverse() * c.truth[150] * SE3(rotationZ(0.25), Eigen::Vector3d(0.0, 2.5, 0.0));
  const Comparison r = withFalseLoops({{50, 150, wrong}}, true);
  ASSERT_EQ(r.states.size(), 1u);
  EXPECT_EQ(r.states[0], LoopState::Inconsistent);
  EXPECT_EQ(r.summary.loops_rejected, 1);
  EXPECT_EQ(r.summary.loops_active, static_cast<int>(kRevisits.size()));
  EXPECT_GE(r.summary.solves, 2);
  const double rms_clean = rmsPositionError(r.clean, c.truth), rms_dirty = rmsPositionError(r.dirty, c.truth);
  EXPECT_LT(std::abs(rms_dirty - rms_clean), 0.03 * rms_clean + 1e-3) << rms_clean << " vs " << rms_dirty;
  EXPECT_LT(maxPositionDifference(r.dirty, r.clean), 0.01);
}

TEST(PoseGraph, FalseLoopAloneDoesNotMoveTheGraph) {
  const SE3 wrong(rotationZ(-0.2), Eigen::Vector3d(1.0, -0.5, 0.1));
  const Comparison r = withFalseLoops({{30, 160, wrong}}, false);
  ASSERT_EQ(r.states.size(), 1u);
  EXPECT_EQ(r.states[0], LoopState::OdometryGate);
  EXPECT_LT(maxPositionDifference(r.dirty, r.clean), 1e-3);
}

TEST(PoseGraph, ALoopWhoseGravityDisagreesIsRejected) {
  std::mt19937 rng(5);
  const Chain c = twoLaps(rng);
  PoseGraph g = graphOf(c);
  // The true revisit, tilted by 0.2 rad about the match's x axis (roll is observable: impossible).
  const SE3 tilted =
      SE3(so3::expQuat(Eigen::Vector3d(0.2, 0.0, 0.0)), Eigen::Vector3d::Zero()) * trueLoop(c, 50, 150, rng);
  const std::size_t bad = g.addLoop(id(50), id(150), tilted);
  const std::size_t good = g.addLoop(id(50), id(150), trueLoop(c, 50, 150, rng));
  EXPECT_EQ(g.loopState(bad), LoopState::OdometryGate);
  EXPECT_TRUE(g.loopActive(good));
}

/// Segment 1: keyframes 0-99 (first lap), segment 2: 100-199 after a reset, its odometry continuing
/// from a wrong pose (2 m and 0.5 rad off) with its own drift.
struct TwoSegments {
  Chain c;
  PoseGraph g{driftingOdometry()};
};

TwoSegments twoSegments(std::mt19937& rng) {
  TwoSegments s;
  for (int k = 0; k < 200; ++k) s.c.truth.push_back(truePose(k));
  s.c.odom = odometry(s.c.truth, 0, 99, s.c.truth[0], 0.001, 0.003, 0.003, rng);
  const SE3 jump(rotationZ(0.5), Eigen::Vector3d(1.5, -1.2, 0.3));
  const std::vector<SE3> second = odometry(s.c.truth, 100, 199, jump * s.c.truth[100], -0.0008, -0.003, -0.002, rng);
  s.c.odom.insert(s.c.odom.end(), second.begin(), second.end());
  for (std::size_t k = 0; k < 200; ++k) s.g.addKeyframe(id(static_cast<int>(k)), s.c.odom[k], k == 100);
  return s;
}

double loopError(const PoseGraph& g, const Chain& c, int m, int q) {
  const SE3 est = g.pose(id(m)).inverse() * g.pose(id(q));
  const SE3 truth = c.truth[static_cast<std::size_t>(m)].inverse() * c.truth[static_cast<std::size_t>(q)];
  return (est.translation() - truth.translation()).norm();
}

TEST(PoseGraph, ASegmentJoinedByLoopsIsMovedOntoTheOlderOne) {
  std::mt19937 rng(6);
  TwoSegments s = twoSegments(rng);
  // Not joined: each segment keeps its own gauge (here both where the odometry put them).
  s.g.optimize();
  EXPECT_LT(maxPositionDifference(poses(s.g), s.c.odom), 1e-6);
  const double before = loopError(s.g, s.c, 50, 150);
  EXPECT_GT(before, 2.0);
  for (const int q : kRevisits) s.g.addLoop(id(q - 100), id(q), trueLoop(s.c, q - 100, q, rng));
  const PoseGraphSummary sum = s.g.optimize();
  EXPECT_TRUE(sum.converged);
  EXPECT_EQ(sum.loops_active, static_cast<int>(kRevisits.size()));
  for (const int q : {105, 135, 155, 185})  // revisits that carry no loop of their own
    EXPECT_LT(loopError(s.g, s.c, q - 100, q), 0.15) << q;
  // The first segment's gauge stays put; drift() is the second segment's correction.
  EXPECT_LT((s.g.pose(id(0)).translation() - s.c.odom[0].translation()).norm(), 1e-9);
  const SE3 newest = s.g.drift() * s.c.odom.back();
  EXPECT_LT((newest.translation() - s.g.pose(id(199)).translation()).norm(), 1e-9);
}

TEST(PoseGraph, AFalseJoinIsUndoneWhenTrueLoopsArrive) {
  std::mt19937 rng(7);
  TwoSegments s = twoSegments(rng);
  // Alone, a wrong join cannot be told from a true one (no odometry between segments): accepted.
  const SE3 wrong = s.c.truth[40].inverse() * s.c.truth[140] * SE3(rotationZ(0.4), Eigen::Vector3d(3.0, 0.0, 0.0));
  const std::size_t bad = s.g.addLoop(id(40), id(140), wrong);
  s.g.optimize();
  EXPECT_TRUE(s.g.loopActive(bad));
  EXPECT_GT(loopError(s.g, s.c, 50, 150), 1.0);
  for (const int q : kRevisits) s.g.addLoop(id(q - 100), id(q), trueLoop(s.c, q - 100, q, rng));
  const PoseGraphSummary sum = s.g.optimize();
  EXPECT_EQ(s.g.loopState(bad), LoopState::Inconsistent);
  EXPECT_EQ(sum.loops_rejected, 1);
  for (const int q : {105, 135, 155, 185}) EXPECT_LT(loopError(s.g, s.c, q - 100, q), 0.15) << q;
}

TEST(PoseGraph, BadUseIsAClearError) {
  PoseGraph g;
  g.addKeyframe(5, SE3());
  g.addKeyframe(7, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 0, 0)));
  const auto message = [](auto&& f) {
    try {
      f();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([&] { g.addKeyframe(7, SE3()); }).find("not greater than the previous id 7"), std::string::npos);
  EXPECT_NE(message([&] { g.addKeyframe(3, SE3()); }).find("keyframe id 3"), std::string::npos);
  EXPECT_NE(message([&] { g.addLoop(5, 9, SE3()); }).find("no keyframe with id 9"), std::string::npos);
  EXPECT_NE(message([&] { g.addLoop(4, 7, SE3()); }).find("field 'match'"), std::string::npos);
  EXPECT_NE(message([&] { g.addLoop(7, 7, SE3()); }).find("two keyframes"), std::string::npos);
  EXPECT_NE(message([&] { g.pose(6); }).find("no keyframe with id 6"), std::string::npos);
  EXPECT_NE(message([&] { g.loopActive(0); }).find("no loop 0"), std::string::npos);
  const SE3 nan(Eigen::Quaterniond::Identity(), Eigen::Vector3d(std::nan(""), 0, 0));
  EXPECT_NE(message([&] { g.addKeyframe(8, nan); }).find("non-finite"), std::string::npos);
  EXPECT_NE(message([&] { g.addLoop(5, 7, nan); }).find("non-finite"), std::string::npos);
  EXPECT_EQ(g.size(), 2u);
  EXPECT_EQ(g.loops(), 0u);
  PoseGraphOptions o;
  o.sequential_edges = 0;
  EXPECT_NE(message([&] { PoseGraph bad(o); }).find("loop.pose_graph.sequential_edges"), std::string::npos);
}

TEST(PoseGraph, SequentialEdgesFollowTheDistanceTravelled) {
  // Two keyframes 0.01 m apart and two 2 m apart, each pair then joined by the same loop that
  // disagrees with the odometry by 3 cm: the short edge (sigma near its floor) barely gives, the
  // long one (sigma grows with distance) follows the loop.
  PoseGraphOptions o;
  o.loop_sigma_m = 0.005;
  const auto pull = [&o](double step) {
    PoseGraph g(o);
    g.addKeyframe(1, SE3());
    g.addKeyframe(2, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(step, 0, 0)));
    g.addLoop(1, 2, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(step + 0.03, 0, 0)));
    g.optimize();
    return g.pose(2).translation().x() - step;  // how far the loop moved keyframe 2
  };
  const double near = pull(0.01), far = pull(2.0);
  EXPECT_LT(near, 0.01);
  EXPECT_GT(far, 0.02);
  // The expected weighted means: the loop's sigma against the edge's, in quadrature.
  const double sl = o.loop_sigma_m, se = std::hypot(o.sequential_sigma_m, o.sequential_sigma_m_per_m * 2.0);
  EXPECT_NEAR(far, 0.03 * se * se / (se * se + sl * sl), 2e-3);
}

TEST(PoseGraph, ALoopsCovarianceSetsItsWeight) {
  // The 6-DoF covariance of T_match_query becomes the 4-DoF one: t = t0 + R rho, yaw from phi.
  std::mt19937 rng(8);
  const Chain c = twoLaps(rng);
  PoseGraph g = graphOf(c);
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Zero();
  cov.diagonal() << 1e-4, 4e-4, 9e-4, 1e-6, 4e-6, 9e-6;
  const SE3 T = trueLoop(c, 50, 150, rng);
  const std::size_t l = g.addLoop(id(50), id(150), T, &cov);
  const Eigen::Matrix4d C = g.loopCovariance(l);
  const PoseGraphOptions& o = g.options();
  const Eigen::Matrix3d R = T.rotation();
  const Eigen::Matrix3d want_t =
      R * cov.topLeftCorner<3, 3>() * R.transpose() + o.loop_floor_m * o.loop_floor_m * Eigen::Matrix3d::Identity();
  EXPECT_TRUE((C.topLeftCorner<3, 3>().isApprox(want_t, 1e-9)));
  // The yaw variance: numerically, the spread of the yaw over samples of phi.
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Matrix3d R_W_q = c.odom[50].rotation() * R;
  double var = 0.0;
  const int samples = 20000;
  for (int k = 0; k < samples; ++k) {
    const Eigen::Vector3d phi(1e-3 * n(rng), 2e-3 * n(rng), 3e-3 * n(rng));
    const double dy = wrapAngle(yawOf(R_W_q * so3::exp(phi)) - yawOf(R_W_q));
    var += dy * dy / samples;
  }
  EXPECT_NEAR(C(3, 3) - o.loop_floor_yaw_rad * o.loop_floor_yaw_rad, var, 0.05 * var);
  // Without a covariance: the fixed sigmas.
  const std::size_t plain = g.addLoop(id(50), id(150), T);
  EXPECT_NEAR(g.loopCovariance(plain)(0, 0), o.loop_sigma_m * o.loop_sigma_m, 1e-15);
  EXPECT_NEAR(g.loopCovariance(plain)(3, 3), o.loop_sigma_yaw_rad * o.loop_sigma_yaw_rad, 1e-15);
}

TEST(PoseGraph, AnUncertainLoopPullsLessThanACertainOne) {
  const auto pull = [](double sigma) {
    PoseGraph g;
    g.addKeyframe(1, SE3());
    g.addKeyframe(2, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1.0, 0, 0)));
    Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Identity() * 1e-6;
    cov.topLeftCorner<3, 3>() *= sigma * sigma / 1e-6;
    g.addLoop(1, 2, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1.03, 0, 0)), &cov);
    g.optimize();
    return g.pose(2).translation().x() - 1.0;
  };
  const double certain = pull(0.002), uncertain = pull(0.2);
  EXPECT_GT(certain, 0.02);
  EXPECT_LT(uncertain, 0.01);
}

TEST(CorrectPath, InterpolatesTheKeyframesCorrectionsInTime) {
  const SE3 A(rotationZ(0.0), Eigen::Vector3d(0, 0, 0)), B(rotationZ(0.2), Eigen::Vector3d(1, 0, 0)),
      C(rotationZ(-3.1), Eigen::Vector3d(0, 5, 0));
  const std::vector<KeyframeCorrection> k = {{10, 0, A}, {20, 0, B}, {30, 1, C}};
  const SE3 P(ypr(0.4, 0.1, -0.2), Eigen::Vector3d(2, -1, 0.5));
  const std::vector<Timestamp> t = {5, 15, 20, 24, 26, 40};
  const std::vector<SE3> out = correctPath(k, t, std::vector<SE3>(t.size(), P));
  ASSERT_EQ(out.size(), t.size());
  const auto expectPose = [&](const SE3& got, const SE3& correction, const char* what) {
    const SE3 want = correction * P;
    EXPECT_LT((got.translation() - want.translation()).norm(), 1e-12) << what;
    EXPECT_LT(got.quaternion().angularDistance(want.quaternion()), 1e-12) << what;
  };
  expectPose(out[0], A, "before the first keyframe: its correction");
  expectPose(out[1], SE3(rotationZ(0.1), Eigen::Vector3d(0.5, 0, 0)), "half way: half the yaw and translation");
  expectPose(out[2], B, "at a keyframe: its correction");
  expectPose(out[3], B, "between segments: the nearer keyframe's");
  expectPose(out[4], C, "between segments: the nearer keyframe's");
  expectPose(out[5], C, "after the last keyframe: its correction");
  EXPECT_EQ(correctPath({}, t, std::vector<SE3>(t.size(), P)).size(), t.size());
}

TEST(PoseGraph, EveryOptionIsDescribed) {
  EXPECT_EQ(config::describedFieldCount<PoseGraphOptions>(), config::aggregateFieldCount<PoseGraphOptions>());
}

}  // namespace
}  // namespace dlvins::loop
