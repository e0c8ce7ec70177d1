// The simulator's motion and IMU against independent truth: numeric derivatives of the spline,
// integration of the synthesized IMU, and the statistics of the noise model.
#include <cmath>
#include <cstring>
#include <numeric>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/core/so3.h"
#include "dlvins/sim/imu_synthesizer.h"
#include "dlvins/sim/motion_profile.h"
#include "support/test_paths.h"

namespace dlvins::sim {
namespace {

using ::testing::HasSubstr;
namespace t = dlvins::testing;

Motion preset(const std::string& name, double duration) {
  MotionOptions o;
  o.preset = name;
  o.duration_s = duration;
  return buildMotion(o);
}

TEST(BSplineSE3, DerivativesMatchNumericDifferentiation) {
  for (const auto& name : motionPresetNames()) {
    const Motion m = preset(name, 12.0);
    const Timestamp h = 100'000;  // 0.1 ms
    for (Timestamp t = m.begin_ns + 7'777'777; t < m.end_ns - h; t += 313'000'000) {
      const SplineSample s = m.spline.sample(t);
      const SE3 a = m.spline.pose(t - h), b = m.spline.pose(t + h);
      const double dt = 2e-4;
      const Eigen::Vector3d v_num = (b.translation() - a.translation()) / dt;
      const Eigen::Vector3d w_num = so3::log(a.quaternion().conjugate() * b.quaternion()) / dt;
      const Eigen::Vector3d a_num =
          (m.spline.sample(t + h).v_W - m.spline.sample(t - h).v_W) / dt;
      // omega_B's components in the moving frame B: their rate is alpha_B (omega x omega = 0).
      const Eigen::Vector3d alpha_num = (m.spline.sample(t + h).omega_B - m.spline.sample(t - h).omega_B) / dt;
      EXPECT_LT((s.v_W - v_num).norm(), 1e-5 * (1 + v_num.norm())) << name;
      EXPECT_LT((s.omega_B - w_num).norm(), 1e-5 * (1 + w_num.norm())) << name;
      EXPECT_LT((s.a_W - a_num).norm(), 1e-4 * (1 + a_num.norm())) << name;
      EXPECT_LT((s.alpha_B - alpha_num).norm(), 1e-4 * (1 + alpha_num.norm())) << name;
    }
  }
}

TEST(BSplineSE3, FitFollowsTheProfile) {
  DLVINS_REQUIRE_SHARED();
  MotionOptions o;
  o.profile = (t::sharedDir() / "data/euroc_gt_tum/MH_01_easy.txt").string();
  o.start_s = 40.0;  // the flight
  o.duration_s = 30.0;
  const Motion m = buildMotion(o);
  EXPECT_NEAR(m.durationS(), 30.0, 0.01);
  const io::Trajectory gt = io::readTrajectory(o.profile);
  double max_p = 0.0, max_r = 0.0;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    if (gt.stamps[i] < m.begin_ns || gt.stamps[i] > m.end_ns) continue;
    const SE3 s = m.spline.pose(gt.stamps[i]);
    max_p = std::max(max_p, (s.translation() - gt.poses[i].translation()).norm());
    max_r = std::max(max_r, so3::angle(s.quaternion().conjugate() * gt.poses[i].quaternion()));
  }
  // A smooth fit with 0.1 s knots: within centimetres and a degree of the real flight.
  EXPECT_LT(max_p, 0.03);
  EXPECT_LT(max_r * 180 / M_PI, 1.0);
}

/// Integrates IMU samples from an initial state with RK4; the mid-step measurement is the cubic
/// interpolation of the four nearest samples.
struct State {
  Eigen::Quaterniond q;
  Eigen::Vector3d p, v;
};

std::vector<State> integrate(const ImuSequence& imu, State x, double gravity) {
  const auto& s = imu.samples;
  const double dt = toSeconds(s[1].t_ns - s[0].t_ns);
  const Eigen::Vector3d g(0, 0, -gravity);
  const auto mid = [&](std::size_t k, auto member) {
    if (k == 0 || k + 2 >= s.size()) return Eigen::Vector3d(0.5 * ((s[k].*member) + (s[k + 1].*member)));
    return Eigen::Vector3d((-(s[k - 1].*member) + 9 * (s[k].*member) + 9 * (s[k + 1].*member) - (s[k + 2].*member)) / 16);
  };
  const auto deriv = [&](const State& st, const Eigen::Vector3d& w, const Eigen::Vector3d& f) {
    State d;
    d.q.coeffs() = (st.q * Eigen::Quaterniond(0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z())).coeffs();
    d.p = st.v;
    d.v = st.q * f + g;
    return d;
  };
  const auto step = [](const State& st, const State& d, double h) {
    State o;
    o.q.coeffs() = st.q.coeffs() + h * d.q.coeffs();
    o.p = st.p + h * d.p;
    o.v = st.v + h * d.v;
    return o;
  };
  std::vector<State> out{x};
  for (std::size_t k = 0; k + 1 < s.size(); ++k) {
    const Eigen::Vector3d wm = mid(k, &ImuSample::gyr), fm = mid(k, &ImuSample::acc);
    const State k1 = deriv(x, s[k].gyr, s[k].acc);
    const State k2 = deriv(step(x, k1, dt / 2), wm, fm);
    const State k3 = deriv(step(x, k2, dt / 2), wm, fm);
    const State k4 = deriv(step(x, k3, dt), s[k + 1].gyr, s[k + 1].acc);
    x.q.coeffs() += dt / 6 * (k1.q.coeffs() + 2 * k2.q.coeffs() + 2 * k3.q.coeffs() + k4.q.coeffs());
    x.q.normalize();
    x.p += dt / 6 * (k1.p + 2 * k2.p + 2 * k3.p + k4.p);
    x.v += dt / 6 * (k1.v + 2 * k2.v + 2 * k3.v + k4.v);
    out.push_back(x);
  }
  return out;
}

void expectIntegrationReproducesTruth(const Motion& m, const std::string& label) {
  ImuSynthOptions o;
  o.noise_free = true;
  const Timestamp end = std::min(m.end_ns, m.begin_ns + 10 * kNsPerSecond);
  const ImuSequence imu = synthesizeImu(m.spline, m.begin_ns, end, o);
  ASSERT_EQ(imu.samples.size(), 2001u) << label;
  const SplineSample s0 = m.spline.sample(m.begin_ns);
  const std::vector<State> path = integrate(imu, {s0.T_W_B.quaternion(), s0.T_W_B.translation(), s0.v_W}, o.gravity);
  double max_p = 0.0, max_r = 0.0;
  for (std::size_t k = 0; k < path.size(); ++k) {
    const SE3 truth = m.spline.pose(imu.samples[k].t_ns);
    max_p = std::max(max_p, (path[k].p - truth.translation()).norm());
    max_r = std::max(max_r, so3::angle(path[k].q.conjugate() * truth.quaternion()));
  }
  EXPECT_LT(max_r * 180.0 / M_PI, 0.01) << label;
  EXPECT_LT(max_p, 1e-3) << label;
  ::testing::Test::RecordProperty(label + "_max_position_error_m", std::to_string(max_p));
  ::testing::Test::RecordProperty(label + "_max_rotation_error_deg", std::to_string(max_r * 180.0 / M_PI));
}

TEST(ImuSynthesis, NoiseFreeImuIntegratesToTheGroundTruthForEveryPreset) {
  for (const auto& name : motionPresetNames()) expectIntegrationReproducesTruth(preset(name, 10.0), name);
}

TEST(ImuSynthesis, NoiseFreeImuIntegratesToTheGroundTruthOfARealProfile) {
  DLVINS_REQUIRE_SHARED();
  MotionOptions o;
  o.profile = (t::sharedDir() / "data/euroc_gt_tum/V1_01_easy.txt").string();
  o.start_s = 30.0;
  o.duration_s = 10.0;
  expectIntegrationReproducesTruth(buildMotion(o), "V1_01_easy");
}

/// IMU mounted off the body origin and rotated: 0.1, -0.05, 0.2 m; roll 20, pitch -10, yaw 30 deg.
SE3 offsetImu() {
  const double k = M_PI / 180.0;
  const Eigen::Quaterniond q = Eigen::AngleAxisd(30 * k, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(-10 * k, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(20 * k, Eigen::Vector3d::UnitX());
  return SE3(q, Eigen::Vector3d(0.1, -0.05, 0.2));
}

TEST(ImuSynthesis, OffsetImuMeasuresTheDerivativesOfItsOwnPose) {
  // Independent truth: finite differences of the IMU's pose T_W_I(t) = T_W_B(t) T_B_I (poses only),
  // gyro = log(R_W_I(t-h)^T R_W_I(t+h)) / 2h, acc = R_W_I^T (second difference of p_W_I - g_W).
  const SE3 T_B_I = offsetImu();
  ImuSynthOptions o;
  o.noise_free = true;
  const Eigen::Vector3d g_W(0, 0, -o.gravity);
  for (const auto& name : motionPresetNames()) {
    const Motion m = preset(name, 10.0);
    const ImuSequence imu = synthesizeImu(m.spline, m.begin_ns, m.end_ns, o, T_B_I);
    const ImuSequence body = synthesizeImu(m.spline, m.begin_ns, m.end_ns, o);
    ASSERT_EQ(imu.samples.size(), body.samples.size());
    // Steps: 0.1 ms for the first difference (truncation h^2/6 omega''), 1 ms for the second
    // (rounding eps |p| / h^2 grows fast below that).
    const Timestamp hw = 100'000, h = 1'000'000;
    const double hws = toSeconds(hw), hs = toSeconds(h);
    double worst_w = 0.0, worst_a = 0.0, lever = 0.0;
    for (std::size_t k = 1; k + 1 < imu.samples.size(); ++k) {
      const Timestamp t = imu.samples[k].t_ns;
      // Away from knots, where the jerk jumps and a second difference would be off by jump * h / 6.
      const Timestamp u = (t - m.spline.beginTime()) % m.spline.knotSpacing();
      if (u < 2 * h || u > m.spline.knotSpacing() - 2 * h) continue;
      const SE3 a = m.spline.pose(t - h) * T_B_I, b = m.spline.pose(t) * T_B_I, c = m.spline.pose(t + h) * T_B_I;
      const SE3 aw = m.spline.pose(t - hw) * T_B_I, cw = m.spline.pose(t + hw) * T_B_I;
      const Eigen::Vector3d w_num = so3::log(aw.quaternion().conjugate() * cw.quaternion()) / (2 * hws);
      const Eigen::Vector3d acc_W = (c.translation() - 2.0 * b.translation() + a.translation()) / (hs * hs);
      const Eigen::Vector3d f_num = b.quaternion().conjugate() * (acc_W - g_W);
      worst_w = std::max(worst_w, (imu.samples[k].gyr - w_num).norm() / (1 + w_num.norm()));
      worst_a = std::max(worst_a, (imu.samples[k].acc - f_num).norm() / (1 + f_num.norm()));
      // The body-frame signal rotated into I differs from it by the lever-arm acceleration only.
      lever = std::max(lever, (T_B_I.quaternion().conjugate() * body.samples[k].acc - imu.samples[k].acc).norm());
    }
    // Relative errors: at most 2e-7 and 8e-6 (the hand-held shake), 1e-8 elsewhere.
    EXPECT_LT(worst_w, 1e-6) << name;
    EXPECT_LT(worst_a, 5e-5) << name;
    EXPECT_GT(lever, 1e-3) << name << ": the lever arm must show";
  }
}

TEST(ImuSynthesis, OffsetImuIntegratesToItsOwnPose) {
  // RK4 of the offset IMU's samples from the IMU's initial state follows T_W_B(t) T_B_I.
  const SE3 T_B_I = offsetImu();
  const Motion m = preset("aerial_fast", 10.0);
  ImuSynthOptions o;
  o.noise_free = true;
  const ImuSequence imu = synthesizeImu(m.spline, m.begin_ns, m.begin_ns + 10 * kNsPerSecond, o, T_B_I);
  const SplineSample s0 = m.spline.sample(m.begin_ns);
  const SE3 T0 = s0.T_W_B * T_B_I;
  const Eigen::Vector3d v0 = s0.v_W + s0.T_W_B.quaternion() * s0.omega_B.cross(T_B_I.translation());
  const std::vector<State> path = integrate(imu, {T0.quaternion(), T0.translation(), v0}, o.gravity);
  double max_p = 0.0, max_r = 0.0;
  for (std::size_t k = 0; k < path.size(); ++k) {
    const SE3 truth = m.spline.pose(imu.samples[k].t_ns) * T_B_I;
    max_p = std::max(max_p, (path[k].p - truth.translation()).norm());
    max_r = std::max(max_r, so3::angle(path[k].q.conjugate() * truth.quaternion()));
  }
  EXPECT_LT(max_r * 180.0 / M_PI, 0.01);
  EXPECT_LT(max_p, 1e-3);
}

TEST(ImuSynthesis, IdentityImuPoseIsTheBodyFrameToTheBit) {
  // With noise and biases: an explicit identity T_B_I changes nothing, not even a -0.0.
  const Motion m = preset("handheld", 4.0);
  ImuSynthOptions o;
  const ImuSequence a = synthesizeImu(m.spline, m.begin_ns, m.end_ns, o);
  const ImuSequence b =
      synthesizeImu(m.spline, m.begin_ns, m.end_ns, o, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero()));
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    ASSERT_EQ(std::memcmp(a.samples[k].gyr.data(), b.samples[k].gyr.data(), sizeof(double) * 3), 0) << k;
    ASSERT_EQ(std::memcmp(a.samples[k].acc.data(), b.samples[k].acc.data(), sizeof(double) * 3), 0) << k;
  }
}

TEST(ImuSynthesis, StaticBodyMeasuresGravityOnly) {
  // The first 2 s of the handheld preset are static: |acc| = g, gyro = 0.
  const Motion m = preset("handheld", 4.0);
  ImuSynthOptions o;
  o.noise_free = true;
  const ImuSequence imu = synthesizeImu(m.spline, m.begin_ns + kNsPerSecond / 2, m.begin_ns + kNsPerSecond, o);
  for (const auto& s : imu.samples) {
    EXPECT_NEAR(s.acc.norm(), 9.81, 1e-6);
    EXPECT_LT(s.gyr.norm(), 1e-6);
    // EuRoC body x points up: specific force along +x.
    EXPECT_NEAR(s.acc.x(), 9.81, 1e-3);
  }
}

TEST(ImuSynthesis, WhiteNoiseHasTheConfiguredDiscreteSigma) {
  const Motion m = preset("ground_robot", 60.0);
  ImuSynthOptions noisy, clean;
  clean.noise_free = true;
  noisy.noise.gyro_random_walk = 0.0;
  noisy.noise.accel_random_walk = 0.0;
  noisy.initial_gyro_bias_sigma = noisy.initial_accel_bias_sigma = 0.0;
  const ImuSequence a = synthesizeImu(m.spline, m.begin_ns, m.end_ns, noisy);
  const ImuSequence b = synthesizeImu(m.spline, m.begin_ns, m.end_ns, clean);
  double sg = 0.0, sa = 0.0;
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    sg += (a.samples[i].gyr - b.samples[i].gyr).squaredNorm();
    sa += (a.samples[i].acc - b.samples[i].acc).squaredNorm();
  }
  const double n = 3.0 * static_cast<double>(a.samples.size());
  EXPECT_NEAR(std::sqrt(sg / n), noisy.noise.gyro_noise_density * std::sqrt(200.0), 0.02 * 1.6968e-4 * std::sqrt(200.0));
  EXPECT_NEAR(std::sqrt(sa / n), noisy.noise.accel_noise_density * std::sqrt(200.0), 0.02 * 2e-3 * std::sqrt(200.0));
}

TEST(ImuSynthesis, BiasVarianceGrowsLinearlyWithTime) {
  // Var(b(t) - b(0)) = sigma_rw^2 t per axis, over many seeds; checked at 2 s and 8 s.
  const Motion m = preset("ground_robot", 8.0);
  ImuSynthOptions o;
  const int runs = 300;
  double vg2 = 0, vg8 = 0, va2 = 0, va8 = 0;
  for (int r = 0; r < runs; ++r) {
    o.seed = 1000 + static_cast<std::uint64_t>(r);
    const ImuSequence imu = synthesizeImu(m.spline, m.begin_ns, m.begin_ns + 8 * kNsPerSecond, o);
    vg2 += (imu.gyro_bias[400] - imu.gyro_bias[0]).squaredNorm();
    vg8 += (imu.gyro_bias[1600] - imu.gyro_bias[0]).squaredNorm();
    va2 += (imu.accel_bias[400] - imu.accel_bias[0]).squaredNorm();
    va8 += (imu.accel_bias[1600] - imu.accel_bias[0]).squaredNorm();
  }
  const double n = 3.0 * runs;  // 900 samples: the estimate is within ~10 % (2 sigma)
  const double g2 = std::pow(o.noise.gyro_random_walk, 2), a2 = std::pow(o.noise.accel_random_walk, 2);
  EXPECT_NEAR(vg2 / n, g2 * 2.0, 0.12 * g2 * 2.0);
  EXPECT_NEAR(vg8 / n, g2 * 8.0, 0.12 * g2 * 8.0);
  EXPECT_NEAR(va2 / n, a2 * 2.0, 0.12 * a2 * 2.0);
  EXPECT_NEAR(va8 / n, a2 * 8.0, 0.12 * a2 * 8.0);
}

TEST(ImuSynthesis, SameSeedSameSignal) {
  const Motion m = preset("loop", 3.0);
  ImuSynthOptions o;
  const ImuSequence a = synthesizeImu(m.spline, m.begin_ns, m.end_ns, o);
  const ImuSequence b = synthesizeImu(m.spline, m.begin_ns, m.end_ns, o);
  o.seed = 2;
  const ImuSequence c = synthesizeImu(m.spline, m.begin_ns, m.end_ns, o);
  EXPECT_EQ(a.samples.back().acc, b.samples.back().acc);
  EXPECT_NE(a.samples.back().acc, c.samples.back().acc);
}

TEST(MotionPresets, LoopRevisitsTheStartAndGroundRobotIsSlow) {
  // At rest for 2 s, then (once at speed) the same place and heading every 20 s.
  const Motion loop = preset("loop", 46.0);
  const SE3 rest0 = loop.spline.pose(loop.begin_ns), rest1 = loop.spline.pose(loop.begin_ns + 1 * kNsPerSecond);
  EXPECT_LT((rest0.translation() - rest1.translation()).norm(), 1e-3);
  const SE3 a = loop.spline.pose(loop.begin_ns + 25 * kNsPerSecond), b = loop.spline.pose(loop.begin_ns + 45 * kNsPerSecond);
  EXPECT_LT((a.translation() - b.translation()).norm(), 0.02);
  EXPECT_LT(a.quaternion().angularDistance(b.quaternion()), 0.01);
  const SE3 half = loop.spline.pose(loop.begin_ns + 35 * kNsPerSecond);
  EXPECT_GT((a.translation() - half.translation()).norm(), 5.0);
  const Motion robot = preset("ground_robot", 30.0);
  double max_speed = 0.0, max_z = 0.0;
  for (Timestamp t = robot.begin_ns; t < robot.end_ns; t += 100'000'000) {
    const auto s = robot.spline.sample(t);
    max_speed = std::max(max_speed, s.v_W.norm());
    max_z = std::max(max_z, std::abs(s.T_W_B.translation().z() - 0.4));
  }
  EXPECT_LT(max_speed, 0.6);
  EXPECT_LT(max_z, 0.01);
  const Motion fast = preset("aerial_fast", 30.0);
  double fastest = 0.0;
  for (Timestamp t = fast.begin_ns; t < fast.end_ns; t += 100'000'000)
    fastest = std::max(fastest, fast.spline.sample(t).v_W.norm());
  EXPECT_GT(fastest, 2.0);
}

TEST(MotionBadInput, UnknownPresetTooShortGapsAndUnreadable) {
  MotionOptions o;
  o.preset = "rocket";
  try {
    buildMotion(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "--preset");
    EXPECT_THAT(e.what(), HasSubstr("handheld"));
  }
  const auto dir = t::makeTempDir("motion");
  std::string text;
  for (int i = 0; i < 100; ++i) text += fmt::format("{}.0{} 0 0 {} 0 0 0 1\n", 100 + i / 10, i % 10, 0.01 * i);
  const auto short_profile = t::writeFile(dir / "short.tum", text);
  o.profile = short_profile.string();
  o.duration_s = 60.0;
  try {
    buildMotion(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, short_profile.string());
    EXPECT_THAT(e.what(), HasSubstr("profile is too short"));
  }
  std::string gappy = "# t x y z qx qy qz qw\n";
  for (int i = 0; i < 50; ++i) gappy += fmt::format("{} {} 0 0 0 0 0 1\n", i * 0.1 + (i >= 30 ? 5.0 : 0.0), 0.01 * i);
  const auto gap_profile = t::writeFile(dir / "gap.tum", gappy);
  o.profile = gap_profile.string();
  o.duration_s = 0.0;
  try {
    buildMotion(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().line, 32);  // header + 30 poses, then the jump
    EXPECT_EQ(e.where().field, "timestamp");
    EXPECT_THAT(e.what(), HasSubstr("gap of 5.100 s"));
  }
  o.profile = (dir / "missing.tum").string();
  EXPECT_THROW(buildMotion(o), InputError);
}

}  // namespace
}  // namespace dlvins::sim
