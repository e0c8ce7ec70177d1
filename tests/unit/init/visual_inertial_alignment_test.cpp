// Initialization against the simulator's truth: gyro bias, metric scale, gravity direction and
// velocities recovered from an up-to-scale visual structure plus a noisy, biased IMU.
#include "dlvins/init/visual_inertial_alignment.h"

#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "dlvins/core/so3.h"
#include "dlvins/sim/imu_synthesizer.h"
#include "dlvins/sim/motion_profile.h"
#include "dlvins/sim/sequence_writer.h"
#include "support/test_paths.h"

namespace dlvins::init {
namespace {

namespace t = dlvins::testing;

struct Outcome {
  double scale_error = 0.0;      ///< relative
  double gravity_error_deg = 0.0;
  double gyro_bias_error = 0.0;  ///< [rad/s]
  double max_velocity_error = 0.0;
  bool ok = false;
};

Outcome run(const sim::MotionOptions& mo, double start_s, int keyframes, double spacing_s, std::uint64_t seed) {
  const sim::Motion motion = sim::buildMotion(mo);
  sim::ImuSynthOptions io;
  io.seed = seed;
  const sim::ImuSequence imu = sim::synthesizeImu(motion.spline, motion.begin_ns, motion.end_ns, io);
  const SE3 T_B_C = sim::builtinCameras("euroc", false).front().T_B_C;
  const auto first = static_cast<std::size_t>(start_s * 200.0);
  const auto step = static_cast<std::size_t>(spacing_s * 200.0);
  const double visual_scale = 0.37;  // the visual structure is 0.37x metric
  const SE3 T_W_C0 = motion.spline.pose(imu.samples[first].t_ns) * T_B_C;
  std::vector<std::unique_ptr<imu::Preintegration>> pres;
  std::vector<VisualFrame> frames;
  for (int k = 0; k < keyframes; ++k) {
    const std::size_t idx = first + static_cast<std::size_t>(k) * step;
    SE3 T_r_C = T_W_C0.inverse() * (motion.spline.pose(imu.samples[idx].t_ns) * T_B_C);
    T_r_C.translation() *= visual_scale;
    VisualFrame f{T_r_C, nullptr};
    if (k + 1 < keyframes) {
      pres.push_back(std::make_unique<imu::Preintegration>(imu.samples[idx], Eigen::Vector3d::Zero(),
                                                           Eigen::Vector3d::Zero()));
      for (std::size_t s = idx + 1; s <= idx + step; ++s) pres.back()->push(imu.samples[s]);
      f.to_next = pres.back().get();
    }
    frames.push_back(f);
  }
  Outcome out;
  const Eigen::Vector3d bg = estimateGyroBias(frames, T_B_C);
  out.gyro_bias_error = (bg - imu.gyro_bias[first]).norm();
  for (auto& p : pres) p->repropagate(Eigen::Vector3d::Zero(), bg);
  const auto result = alignVisualInertial(frames, T_B_C);
  if (!result) return out;
  out.ok = true;
  out.scale_error = std::abs(result->scale * visual_scale - 1.0);
  const Eigen::Vector3d g_true = T_W_C0.rotation().transpose() * Eigen::Vector3d(0, 0, -9.81);
  out.gravity_error_deg = std::acos(std::clamp(g_true.normalized().dot(result->gravity_r.normalized()), -1.0, 1.0)) *
                          180.0 / std::numbers::pi;
  for (int k = 0; k < keyframes; ++k) {
    const std::size_t idx = first + static_cast<std::size_t>(k) * step;
    const Eigen::Vector3d v_true = T_W_C0.rotation().transpose() * motion.spline.sample(imu.samples[idx].t_ns).v_W;
    out.max_velocity_error = std::max(out.max_velocity_error, (result->velocities_r[static_cast<std::size_t>(k)] - v_true).norm());
  }
  return out;
}

TEST(VisualInertialAlignment, DISABLED_Sweep) {
  for (const auto& preset : sim::motionPresetNames())
    for (const double spacing : {0.1, 0.2, 0.3})
      for (const std::uint64_t seed : {1u, 2u, 3u}) {
        sim::MotionOptions mo;
        mo.preset = preset;
        mo.duration_s = 12.0;
        const Outcome o = run(mo, 3.0, 11, spacing, seed);
        std::printf("%-12s spacing %.1f seed %lu: ok %d scale %.4f grav %.3f deg bg %.5f v %.3f\n", preset.c_str(),
                    spacing, static_cast<unsigned long>(seed), o.ok, o.scale_error, o.gravity_error_deg,
                    o.gyro_bias_error, o.max_velocity_error);
      }
}

TEST(VisualInertialAlignment, RecoversScaleGravityAndBiasOnExcitingMotion) {
  // The loop preset is left out on purpose: its constant-speed circle (0.3 m/s^2 centripetal)
  // does not make the scale observable against a 0.05 m/s^2 accelerometer bias within 2 s;
  // the estimator must wait for excitation there (see the sweep, DISABLED_Sweep).
  for (const std::string preset : {"handheld", "aerial_fast", "ground_robot"}) {
    sim::MotionOptions mo;
    mo.preset = preset;
    mo.duration_s = 12.0;
    // 11 keyframes 0.2 s apart (a 2 s window, as VINS's keyframes span), starting 3 s in.
    for (const std::uint64_t seed : {1u, 2u, 3u}) {
      const Outcome o = run(mo, 3.0, 11, 0.2, seed);
      ASSERT_TRUE(o.ok) << preset;
      EXPECT_LT(o.scale_error, 0.05) << preset << " seed " << seed;
      EXPECT_LT(o.gravity_error_deg, 1.0) << preset << " seed " << seed;
      EXPECT_LT(o.gyro_bias_error, 3e-3) << preset << " seed " << seed;
      EXPECT_LT(o.max_velocity_error, 0.1) << preset << " seed " << seed;
    }
  }
}

TEST(VisualInertialAlignment, RecoversScaleOnARealMotionProfile) {
  DLVINS_REQUIRE_SHARED();
  sim::MotionOptions mo;
  mo.profile = (t::sharedDir() / "data/euroc_gt_tum/MH_01_easy.txt").string();
  mo.start_s = 5.0;  // the hand-held wake-up shake of MH_01
  mo.duration_s = 10.0;
  const Outcome o = run(mo, 2.0, 11, 0.2, 7);
  ASSERT_TRUE(o.ok);
  EXPECT_LT(o.scale_error, 0.05);
  EXPECT_LT(o.gravity_error_deg, 1.0);
}

TEST(VisualInertialAlignment, TooFewFramesIsRejected) {
  std::vector<VisualFrame> two(2);
  EXPECT_FALSE(alignVisualInertial(two, SE3()).has_value());
}

TEST(VisualInertialAlignment, GravityAlignedRotationMapsGravityDown) {
  const Eigen::Vector3d g(1.0, -2.0, 3.0);
  const Eigen::Vector3d down = gravityAlignedRotation(g) * g;
  EXPECT_LT((down.normalized() - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
}

}  // namespace
}  // namespace dlvins::init
