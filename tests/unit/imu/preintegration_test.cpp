// Preintegration against the simulator's truth, numeric bias Jacobians and Monte-Carlo covariance.
#include "dlvins/imu/preintegration.h"

#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/so3.h"
#include "dlvins/sim/imu_synthesizer.h"
#include "dlvins/sim/motion_profile.h"

namespace dlvins::imu {
namespace {

const Eigen::Vector3d kGravity(0.0, 0.0, -9.81);

sim::Motion motion(const std::string& preset) {
  sim::MotionOptions o;
  o.preset = preset;
  o.duration_s = 12.0;
  return sim::buildMotion(o);
}

Preintegration preintegrate(const sim::ImuSequence& imu, std::size_t from, std::size_t to, const Eigen::Vector3d& ba,
                            const Eigen::Vector3d& bg, const PreintegrationOptions& o = {}) {
  Preintegration pre(imu.samples[from], ba, bg, o);
  for (std::size_t k = from + 1; k <= to; ++k) pre.push(imu.samples[k]);
  return pre;
}

NavState truthAt(const sim::Motion& m, Timestamp t) {
  const sim::SplineSample s = m.spline.sample(t);
  NavState x;
  x.p = s.T_W_B.translation();
  x.q = s.T_W_B.quaternion();
  x.v = s.v_W;
  return x;
}

TEST(Preintegration, MatchesTheTrueRelativeMotionForEveryPreset) {
  for (const auto& name : sim::motionPresetNames()) {
    const sim::Motion m = motion(name);
    sim::ImuSynthOptions io;
    io.noise_free = true;
    const sim::ImuSequence imu = sim::synthesizeImu(m.spline, m.begin_ns, m.end_ns, io);
    // Keyframe intervals of 0.1, 0.5 and 1 s, as the sliding window sees them.
    for (const std::size_t n : {20u, 100u, 200u}) {
      const std::size_t from = 1000;
      const Preintegration pre = preintegrate(imu, from, from + n, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
      const NavState i = truthAt(m, imu.samples[from].t_ns), j = truthAt(m, imu.samples[from + n].t_ns);
      const Vector15d r = pre.residual(i, j, kGravity);
      EXPECT_LT(r.segment<3>(kP).norm(), 2e-4 * static_cast<double>(n) / 100.0) << name << " n=" << n;
      // Mid-point integration's coning error: ~1e-4 rad per second in the 2 rad/s hand-held shake.
      EXPECT_LT(r.segment<3>(kR).norm(), 1.5e-4 * std::max(1.0, static_cast<double>(n) / 100.0)) << name << " n=" << n;
      EXPECT_LT(r.segment<3>(kV).norm(), 5e-4) << name << " n=" << n;
      EXPECT_NEAR(pre.dt(), static_cast<double>(n) / 200.0, 1e-9);
    }
  }
}

TEST(Preintegration, BiasesAreRemovedAndTheCorrectionIsFirstOrder) {
  const sim::Motion m = motion("handheld");
  sim::ImuSynthOptions io;
  io.noise_free = true;
  const sim::ImuSequence clean = sim::synthesizeImu(m.spline, m.begin_ns, m.end_ns, io);
  sim::ImuSequence biased = clean;
  const Eigen::Vector3d ba(0.05, -0.08, 0.1), bg(0.004, -0.003, 0.006);
  for (auto& s : biased.samples) {
    s.acc += ba;
    s.gyr += bg;
  }
  const std::size_t from = 1400, to = 1600;
  const NavState i = truthAt(m, clean.samples[from].t_ns), j = truthAt(m, clean.samples[to].t_ns);
  // Integrated with the right biases: as good as the clean signal.
  const Preintegration exact = preintegrate(biased, from, to, ba, bg);
  NavState ib = i;
  ib.ba = ba;
  ib.bg = bg;
  NavState jb = j;
  jb.ba = ba;
  jb.bg = bg;
  EXPECT_LT(exact.residual(ib, jb, kGravity).head<9>().norm(), 1e-3);
  // Integrated with zero biases and corrected to first order: close; re-integrated: as exact.
  Preintegration zero = preintegrate(biased, from, to, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_TRUE(zero.needsRepropagation(ba, bg)) << "the accelerometer bias moved 0.14 m/s^2 > 0.1";
  const double first_order = zero.residual(ib, jb, kGravity).head<9>().norm();
  EXPECT_LT(first_order, 5e-3);
  const double uncorrected = zero.residual(i, j, kGravity).head<9>().norm();
  EXPECT_GT(uncorrected, 10 * first_order);
  zero.repropagate(ba, bg);
  EXPECT_LT(zero.residual(ib, jb, kGravity).head<9>().norm(), 1e-3);
}

TEST(Preintegration, BiasJacobiansMatchNumericDifferentiation) {
  const sim::Motion m = motion("aerial_fast");
  sim::ImuSynthOptions io;
  io.noise_free = true;
  const sim::ImuSequence imu = sim::synthesizeImu(m.spline, m.begin_ns, m.end_ns, io);
  const Eigen::Vector3d ba0(0.02, -0.01, 0.03), bg0(0.001, 0.002, -0.001);
  const Preintegration base = preintegrate(imu, 500, 700, ba0, bg0);
  const double h = 1e-6;
  for (int k = 0; k < 6; ++k) {
    Eigen::Vector3d ba = ba0, bg = bg0;
    (k < 3 ? ba : bg)[k % 3] += h;
    const Preintegration plus = preintegrate(imu, 500, 700, ba, bg);
    (k < 3 ? ba : bg)[k % 3] -= 2 * h;
    const Preintegration minus = preintegrate(imu, 500, 700, ba, bg);
    const Eigen::Vector3d dp = (plus.deltaP() - minus.deltaP()) / (2 * h);
    const Eigen::Vector3d dv = (plus.deltaV() - minus.deltaV()) / (2 * h);
    const Eigen::Vector3d dr = so3::log(minus.deltaQ().conjugate() * plus.deltaQ()) / (2 * h);
    const int col = k < 3 ? kBa + k : kBg + k - 3;
    const auto& J = base.jacobian();
    EXPECT_LT((J.block<3, 1>(kP, col) - dp).norm(), 2e-3 * (1 + dp.norm())) << "dp/db col " << k;
    EXPECT_LT((J.block<3, 1>(kV, col) - dv).norm(), 2e-3 * (1 + dv.norm())) << "dv/db col " << k;
    EXPECT_LT((J.block<3, 1>(kR, col) - dr).norm(), 2e-3 * (1 + dr.norm())) << "dR/db col " << k;
  }
}

TEST(Preintegration, CovarianceMatchesMonteCarlo) {
  // 400 noisy realizations of a 1 s interval: the sample covariance of the delta errors agrees
  // with the propagated covariance (diagonal blocks within 20 %).
  const sim::Motion m = motion("handheld");
  sim::ImuSynthOptions clean_opts;
  clean_opts.noise_free = true;
  const sim::ImuSequence clean = sim::synthesizeImu(m.spline, m.begin_ns, m.end_ns, clean_opts);
  const std::size_t from = 1200, to = 1400;
  // The realizations have white noise only, so the prediction leaves out the bias random walks.
  PreintegrationOptions white_only;
  white_only.noise.accel_random_walk = white_only.noise.gyro_random_walk = 0.0;
  const Preintegration ref =
      preintegrate(clean, from, to, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), white_only);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  const ImuNoise noise;
  const double sg = noise.gyro_noise_density * std::sqrt(200.0), sa = noise.accel_noise_density * std::sqrt(200.0);
  Eigen::Matrix<double, 9, 9> sample = Eigen::Matrix<double, 9, 9>::Zero();
  const int runs = 400;
  for (int r = 0; r < runs; ++r) {
    sim::ImuSequence noisy = clean;
    for (std::size_t k = from; k <= to; ++k) {
      noisy.samples[k].gyr += sg * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      noisy.samples[k].acc += sa * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    }
    const Preintegration p = preintegrate(noisy, from, to, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    Eigen::Matrix<double, 9, 1> e;
    e.segment<3>(0) = p.deltaP() - ref.deltaP();
    e.segment<3>(3) = so3::log(ref.deltaQ().conjugate() * p.deltaQ());
    e.segment<3>(6) = p.deltaV() - ref.deltaV();
    sample += e * e.transpose() / runs;
  }
  const Matrix15d& P = ref.covariance();
  for (const int b : {kP, kR, kV}) {
    const double predicted = P.block<3, 3>(b, b).trace();
    const double measured = sample.block<3, 3>(b, b).trace();
    EXPECT_NEAR(measured / predicted, 1.0, 0.2) << "block " << b << " predicted " << predicted << " measured "
                                                << measured;
  }
}

TEST(Preintegration, RepropagationIsTriggeredByLargeBiasChanges) {
  ImuSample s;
  const Preintegration pre(s, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_FALSE(pre.needsRepropagation(Eigen::Vector3d(0.05, 0, 0), Eigen::Vector3d(0, 0.005, 0)));
  EXPECT_TRUE(pre.needsRepropagation(Eigen::Vector3d(0.2, 0, 0), Eigen::Vector3d::Zero()));
  EXPECT_TRUE(pre.needsRepropagation(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.02)));
}

}  // namespace
}  // namespace dlvins::imu
