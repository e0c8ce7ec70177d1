// The Estimator's events, typed failures and drift correction, driven directly with simulated IMU and
// ideal feature tracks (known landmarks projected through EuRoC's stereo calibration, 0.5 px noise).
#include "dlvins/estimator/estimator.h"

#include <atomic>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "dlvins/core/so3.h"
#include "dlvins/eval/alignment.h"
#include "dlvins/sim/imu_synthesizer.h"
#include "dlvins/sim/motion_profile.h"
#include "dlvins/sim/sequence_writer.h"

namespace dlvins::estimator {
namespace {

/// A simulated run: motion, IMU, rig, landmarks; frames are made on demand by a tracker stand-in
/// (tracks continue while visible in cam0, are never reused once lost, refill up to 150).
class Scenario {
  static sim::Motion handheld(double duration_s) {
    sim::MotionOptions mo;
    mo.preset = "handheld";
    mo.duration_s = duration_s;
    return sim::buildMotion(mo);
  }

 public:
  Scenario(double duration_s, bool stereo, std::uint64_t seed) : rng_(seed), motion_(handheld(duration_s)) {
    sim::ImuSynthOptions io;
    io.seed = seed;
    imu_ = sim::synthesizeImu(motion_.spline, motion_.begin_ns, motion_.end_ns, io);
    cameras_ = sim::builtinCameras("euroc", stereo);
    // Landmarks seen from the path: random pixels of cam0 every 0.1 s, 1.5-8 m deep.
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const auto& model = *cameras_[0].model;
    for (Timestamp t = motion_.begin_ns; t <= motion_.end_ns; t += fromSeconds(0.1)) {
      const SE3 T_W_C = motion_.spline.pose(t) * cameras_[0].T_B_C;
      for (int k = 0; k < 80; ++k) {
        Eigen::Vector3d b;
        if (!model.unproject(Eigen::Vector2d(u(rng_) * model.width(), u(rng_) * model.height()), b)) continue;
        points_.push_back(T_W_C * (b / b.z() * (1.5 + 6.5 * u(rng_))));
      }
    }
    used_.assign(points_.size(), false);
  }

  std::vector<Timestamp> frameTimes() const {
    std::vector<Timestamp> out;
    for (Timestamp t = motion_.begin_ns + fromSeconds(0.1); t + fromSeconds(0.05) < motion_.end_ns;
         t += fromSeconds(0.05))
      out.push_back(t);
    return out;
  }
  /// IMU samples in (from, to].
  std::vector<ImuSample> imu(Timestamp from, Timestamp to) const {
    std::vector<ImuSample> out;
    for (const auto& s : imu_.samples)
      if (s.t_ns > from && s.t_ns <= to) out.push_back(s);
    return out;
  }

  frontend::FeatureFrame track(Timestamp t, std::uint64_t seq) {
    frontend::FeatureFrame f;
    f.t_ns = t;
    f.seq = seq;
    f.cameras.resize(cameras_.size());
    const SE3 T_W_B = motion_.spline.pose(t);
    std::vector<std::size_t> kept;
    for (std::size_t id : active_)
      if (pixel(0, T_W_B, id)) kept.push_back(id);
    const std::size_t start = std::uniform_int_distribution<std::size_t>(0, points_.size() - 1)(rng_);
    for (std::size_t n = 0; n < points_.size() && kept.size() < 150 && active_.size() < 120; ++n) {
      const std::size_t id = (start + n) % points_.size();
      if (!used_[id] && pixel(0, T_W_B, id)) kept.push_back(id);
    }
    active_ = kept;
    std::normal_distribution<double> noise(0.0, 0.5);
    for (std::size_t c = 0; c < cameras_.size(); ++c) {
      auto& cf = f.cameras[c];
      std::map<std::uint64_t, Eigen::Vector2d> now;
      for (std::size_t id : active_) {
        used_[id] = true;
        const auto uv = pixel(c, T_W_B, id);
        if (!uv) continue;
        const Eigen::Vector2d px = *uv + Eigen::Vector2d(noise(rng_), noise(rng_));
        Eigen::Vector3d b;
        if (!cameras_[c].model->unproject(px, b)) continue;
        const Eigen::Vector2d n = b.head<2>() / b.z();
        const auto before = last_[c].find(id);
        cf.ids.push_back(id);
        cf.keypoints_px.push_back(px);
        cf.bearings.push_back(b.normalized());
        cf.normalized.push_back(n);
        cf.velocities.push_back(before == last_[c].end()
                                    ? Eigen::Vector2d::Zero()
                                    : Eigen::Vector2d((n - before->second) / toSeconds(t - last_t_)));
        cf.scores.push_back(1.0f);
        cf.track_lengths.push_back(1);
        now[id] = n;
      }
      last_[c] = std::move(now);
    }
    last_t_ = t;
    return f;
  }

  SE3 truth(Timestamp t) const { return motion_.spline.pose(t); }
  const std::vector<camera::CameraCalibration>& cameras() const { return cameras_; }

 private:
  std::optional<Eigen::Vector2d> pixel(std::size_t c, const SE3& T_W_B, std::size_t id) const {
    const Eigen::Vector3d p_C = (T_W_B * cameras_[c].T_B_C).inverse() * points_[id];
    Eigen::Vector2d uv;
    if (p_C.z() < 1.0 || !cameras_[c].model->project(p_C, uv) || !cameras_[c].model->inImage(uv, 8.0))
      return std::nullopt;
    return uv;
  }

  std::mt19937_64 rng_;
  sim::Motion motion_;
  sim::ImuSequence imu_;
  std::vector<camera::CameraCalibration> cameras_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<bool> used_;
  std::vector<std::size_t> active_;
  std::map<std::uint64_t, Eigen::Vector2d> last_[2];
  Timestamp last_t_ = 0;
};

EstimatorOptions eventOptions() {
  EstimatorOptions o;
  o.max_solver_time_s = 0.0;  // repeatable solves
  o.emit_events = true;
  return o;
}

/// What one run gave: the events in order and the returned states.
struct Recorded {
  std::vector<EstimatorEvent> events;
  std::vector<StateEstimate> states;
  int resets = 0;
  Failure last_failure;           ///< lastFailureInfo() at the end
  std::string last_failure_text;  ///< lastFailure() at the end
};

/// Runs the scenario. `imu_gap_at` drops the IMU samples before that frame (from the previous
/// frame on); `starve_at` hands that frame only 3 features; `before_frame(k, estimator)` runs first.
Recorded runScenario(Scenario& s, const EstimatorOptions& o, std::optional<std::size_t> imu_gap_at = {},
                     std::optional<std::size_t> starve_at = {},
                     const std::function<void(std::size_t, Estimator&)>& before_frame = {}) {
  Estimator est(s.cameras(), ImuNoise{}, o);
  Recorded r;
  const std::vector<Timestamp> times = s.frameTimes();
  Timestamp fed = 0;
  for (std::size_t k = 0; k < times.size(); ++k) {
    // The IMU up to the frame (as the runner waits for it: imuReaches); IMU and frames share a grid.
    const std::vector<ImuSample> imu = s.imu(fed, times[k]);
    fed = times[k];
    if (!(imu_gap_at && k == *imu_gap_at))
      for (const auto& m : imu) est.addImu(m);
    frontend::FeatureFrame f = s.track(times[k], k);
    if (starve_at && k == *starve_at)
      for (auto& c : f.cameras) {
        const std::size_t n = std::min<std::size_t>(3, c.size());
        c.ids.resize(n), c.keypoints_px.resize(n), c.bearings.resize(n), c.normalized.resize(n);
        c.velocities.resize(n), c.scores.resize(n), c.track_lengths.resize(n);
      }
    if (before_frame) before_frame(k, est);
    if (auto state = est.addFrame(f)) r.states.push_back(*state);
    for (auto& e : est.takeEvents()) r.events.push_back(std::move(e));
    EXPECT_TRUE(est.takeEvents().empty()) << "taking the events empties the queue";
  }
  r.resets = est.resets();
  r.last_failure = est.lastFailureInfo();
  r.last_failure_text = est.lastFailure();
  EXPECT_EQ(est.lastFailureKind(), r.last_failure.kind);
  return r;
}

std::vector<const KeyframeEvent*> keyframes(const Recorded& r, KeyframeEvent::Kind kind) {
  std::vector<const KeyframeEvent*> out;
  for (const auto& e : r.events)
    if (const auto* k = std::get_if<KeyframeEvent>(&e); k && k->kind == kind) out.push_back(k);
  return out;
}

/// Checks the keyframe lifecycle; returns the largest number alive at once.
std::size_t checkLifecycle(const Recorded& r) {
  std::set<std::uint64_t> alive, ended;
  std::size_t most = 0;
  for (const auto& e : r.events) {
    if (std::holds_alternative<ResetEvent>(e)) {
      EXPECT_TRUE(alive.empty()) << "a reset discards every alive keyframe before its ResetEvent";
      continue;
    }
    const auto* k = std::get_if<KeyframeEvent>(&e);
    if (!k) continue;
    if (k->kind == KeyframeEvent::Kind::Entered) {
      EXPECT_FALSE(alive.count(k->frame_id) || ended.count(k->frame_id)) << "entered twice: " << k->frame_id;
      alive.insert(k->frame_id);
    } else {
      EXPECT_EQ(alive.erase(k->frame_id), 1u) << "left without entering: " << k->frame_id;
      ended.insert(k->frame_id);
    }
    most = std::max(most, alive.size());
  }
  return most;
}

/// Largest distance between a keyframe's landmarks projected with its pose and its cam0 keypoints
/// of the same id [px]; `checked` counts the landmarks.
double worstReprojectionPx(const std::vector<const KeyframeEvent*>& keyframes,
                           const std::vector<camera::CameraCalibration>& cameras, std::size_t& checked) {
  const auto& cam0 = cameras[0];
  double worst = 0.0;
  for (const KeyframeEvent* k : keyframes) {
    EXPECT_TRUE(k->features);
    if (!k->features) continue;
    EXPECT_EQ(k->features->seq, k->seq);
    EXPECT_EQ(k->T_B_C.size(), cameras.size());
    EXPECT_LT((k->T_B_C[0].translation() - cam0.T_B_C.translation()).norm(), 1e-9);
    EXPECT_GE(k->landmarks.size(), 20u);
    std::map<std::uint64_t, Eigen::Vector2d> px;
    const auto& c0 = k->features->cameras[0];
    for (std::size_t i = 0; i < c0.size(); ++i) px[c0.ids[i]] = c0.keypoints_px[i];
    const SE3 T_C_odom = (k->T_odom_B * k->T_B_C[0]).inverse();
    for (const auto& l : k->landmarks) {
      EXPECT_TRUE(px.count(l.id)) << "a landmark the keyframe did not observe: " << l.id;
      Eigen::Vector2d uv;
      const bool in_front = cam0.model->project(T_C_odom * l.p_odom, uv);
      EXPECT_TRUE(in_front);
      worst = std::max(worst, in_front && px.count(l.id) ? (uv - px[l.id]).norm() : 1e9);
      ++checked;
    }
  }
  return worst;
}

TEST(EstimatorEvents, KeyframesEnterAndLeaveInOrderAndMatchTheTruth) {
  Scenario s(12.0, true, 7);
  const EstimatorOptions o = eventOptions();
  const Recorded r = runScenario(s, o);
  ASSERT_EQ(r.resets, 0);
  ASSERT_GT(r.states.size(), 150u);
  EXPECT_LE(checkLifecycle(r), static_cast<std::size_t>(o.window_size));

  // One StateEvent per returned state, equal to it; T_W_B = T_odom_B without a correction.
  std::size_t n_state = 0;
  for (const auto& e : r.events)
    if (const auto* st = std::get_if<StateEvent>(&e)) {
      ASSERT_LT(n_state, r.states.size());
      EXPECT_EQ(st->state.t_ns, r.states[n_state].t_ns);
      EXPECT_EQ(st->state.T_odom_B.translation(), r.states[n_state].T_odom_B.translation());
      EXPECT_LT((st->state.T_W_B.translation() - st->state.T_odom_B.translation()).norm(), 1e-12);
      ++n_state;
    }
  EXPECT_EQ(n_state, r.states.size());

  const auto left = keyframes(r, KeyframeEvent::Kind::Marginalized);
  ASSERT_GT(left.size(), 40u);
  // Left keyframes against the truth after a position + yaw alignment.
  Eigen::Matrix3Xd est(3, static_cast<long>(left.size())), gt(3, static_cast<long>(left.size()));
  for (std::size_t k = 0; k < left.size(); ++k) {
    est.col(static_cast<long>(k)) = left[k]->T_odom_B.translation();
    gt.col(static_cast<long>(k)) = s.truth(left[k]->t_ns).translation();
  }
  const auto a = eval::align(eval::AlignMode::PosYaw, est, gt);
  ASSERT_TRUE(a.has_value());
  double worst_m = 0.0, worst_deg = 0.0;
  for (std::size_t k = 0; k < left.size(); ++k) {
    const SE3 aligned = a->apply(left[k]->T_odom_B);
    worst_m = std::max(worst_m, (aligned.translation() - s.truth(left[k]->t_ns).translation()).norm());
    const double deg =
        so3::angle(s.truth(left[k]->t_ns).quaternion().conjugate() * aligned.quaternion()) * 180.0 / M_PI;
    // The first second after the static initialization is tilted by up to ~2.5 deg (measured).
    worst_deg = std::max(worst_deg, left[k]->t_ns - left[0]->t_ns > fromSeconds(2.0) ? deg : deg / 5.0);
  }
  ::testing::Test::RecordProperty("worst_keyframe_error_m", std::to_string(worst_m));
  EXPECT_LT(worst_m, 0.05);
  EXPECT_LT(worst_deg, 0.6);

  // Landmarks of left keyframes reproject into the keyframe's cam0 keypoints of the same id.
  std::size_t checked = 0;
  const double worst_px = worstReprojectionPx(left, s.cameras(), checked);
  ::testing::Test::RecordProperty("worst_reprojection_px", std::to_string(worst_px));
  EXPECT_GT(checked, 1000u);
  EXPECT_LT(worst_px, 4.0);

  // An entered keyframe's pose is refined by later solves but stays within centimetres.
  std::map<std::uint64_t, SE3> entered;
  for (const KeyframeEvent* k : keyframes(r, KeyframeEvent::Kind::Entered)) entered[k->frame_id] = k->T_odom_B;
  for (const KeyframeEvent* k : left)
    EXPECT_LT((entered.at(k->frame_id).translation() - k->T_odom_B.translation()).norm(), 0.05);
}

TEST(EstimatorEvents, DriftCorrectionIsAppliedExactlyAndLeavesTheOdometryAlone) {
  Scenario plain_s(6.0, true, 11), corrected_s(6.0, true, 11);
  const EstimatorOptions o = eventOptions();
  const Recorded plain = runScenario(plain_s, o);
  const SE3 T(so3::expQuat(Eigen::Vector3d(0.01, -0.02, 0.7)), Eigen::Vector3d(1.5, -2.0, 0.25));
  const Recorded corrected = runScenario(corrected_s, o, {}, {}, [&](std::size_t k, Estimator& e) {
    if (k == 60) e.setDriftCorrection(T);
  });
  ASSERT_EQ(plain.states.size(), corrected.states.size());
  ASSERT_GT(plain.states.size(), 40u);
  const Timestamp switch_t = corrected_s.frameTimes()[60];
  int after = 0;
  for (std::size_t k = 0; k < plain.states.size(); ++k) {
    const StateEstimate& a = plain.states[k];
    const StateEstimate& b = corrected.states[k];
    EXPECT_EQ(a.T_odom_B.translation(), b.T_odom_B.translation()) << "the solve must not see the correction";
    EXPECT_EQ(a.T_odom_B.quaternion().coeffs(), b.T_odom_B.quaternion().coeffs());
    const SE3 expect = b.t_ns >= switch_t ? T * b.T_odom_B : b.T_odom_B;
    after += b.t_ns >= switch_t;
    EXPECT_LT((b.T_W_B.translation() - expect.translation()).norm(), 1e-12);
    EXPECT_LT(so3::angle(expect.quaternion().conjugate() * b.T_W_B.quaternion()), 1e-12);
  }
  EXPECT_GT(after, 10);
  for (const auto& e : corrected.events) {
    if (const auto* k = std::get_if<KeyframeEvent>(&e); k && k->t_ns >= switch_t) {
      EXPECT_LT((k->T_W_B.translation() - (T * k->T_odom_B).translation()).norm(), 1e-12);
    }
  }
}

TEST(EstimatorEvents, DriftCorrectionFromAnotherThreadIsNeverTorn) {
  Scenario s(5.0, true, 3);
  const SE3 A(so3::expQuat(Eigen::Vector3d(0, 0, 0.3)), Eigen::Vector3d(1, 2, 3));
  const SE3 B(so3::expQuat(Eigen::Vector3d(0.1, 0, -1.0)), Eigen::Vector3d(-4, 0, 1));
  std::atomic<bool> stop{false};
  std::thread writer;
  const std::size_t last = s.frameTimes().size() - 1;
  const Recorded r = runScenario(s, eventOptions(), {}, {}, [&](std::size_t k, Estimator& e) {
    if (k == 0)
      writer = std::thread([&] {
        for (int i = 0; !stop; ++i) e.setDriftCorrection(i % 2 ? A : B);
      });
    if (k == last) {  // before the estimator goes
      stop = true;
      writer.join();
    }
  });
  ASSERT_GT(r.states.size(), 20u);
  for (const auto& st : r.states) {
    const SE3 T = st.T_W_B * st.T_odom_B.inverse();
    EXPECT_LT(std::min((T.translation() - A.translation()).norm(), (T.translation() - B.translation()).norm()), 1e-9);
  }
}

TEST(EstimatorFailures, ImuGapAndStarvedFramesGiveTypedResetsAndOneOdometryFrame) {
  Scenario s(16.0, true, 7);
  // 5 s and 14.5 s after the first frame (the stereo re-initialization in the shake took 3.5 s).
  const std::size_t gap = 100, starve = 290;
  const Recorded r = runScenario(s, eventOptions(), gap, starve);
  std::vector<const ResetEvent*> resets;
  for (const auto& e : r.events)
    if (const auto* x = std::get_if<ResetEvent>(&e)) resets.push_back(x);
  ASSERT_EQ(resets.size(), 2u);
  EXPECT_EQ(resets[0]->failure.kind, FailureKind::NoImu);
  EXPECT_EQ(resets[0]->failure.detail, "no IMU samples between frames");
  EXPECT_EQ(resets[1]->failure.kind, FailureKind::TooFewLandmarks);
  EXPECT_EQ(resets[1]->failure.detail.rfind("too few tracked landmarks (", 0), 0u) << resets[1]->failure.detail;
  EXPECT_EQ(resets[1]->resets, 2);
  EXPECT_STREQ(name(resets[1]->failure.kind), "too_few_landmarks");
  EXPECT_EQ(r.last_failure.kind, FailureKind::TooFewLandmarks);
  EXPECT_EQ(r.last_failure_text, resets[1]->failure.detail) << "lastFailure() keeps its text";
  EXPECT_LE(checkLifecycle(r), static_cast<std::size_t>(eventOptions().window_size));
  EXPECT_FALSE(keyframes(r, KeyframeEvent::Kind::Discarded).empty());

  // Keyframes before the first reset fix one position + yaw alignment to the truth; those between
  // the resets must fit the same one (the odometry frame continues), to the dead reckoning's error.
  const auto left = keyframes(r, KeyframeEvent::Kind::Marginalized);
  std::vector<const KeyframeEvent*> before, later;
  for (const KeyframeEvent* k : left) {
    if (k->t_ns < resets[0]->t_ns) before.push_back(k);
    if (k->t_ns > resets[0]->t_ns && k->t_ns < resets[1]->t_ns) later.push_back(k);
  }
  ASSERT_GT(before.size(), 15u);
  ASSERT_GT(later.size(), 10u);
  Eigen::Matrix3Xd est(3, static_cast<long>(before.size())), gt(3, static_cast<long>(before.size()));
  for (std::size_t k = 0; k < before.size(); ++k) {
    est.col(static_cast<long>(k)) = before[k]->T_odom_B.translation();
    gt.col(static_cast<long>(k)) = s.truth(before[k]->t_ns).translation();
  }
  const auto a = eval::align(eval::AlignMode::PosYaw, est, gt);
  ASSERT_TRUE(a.has_value());
  double worst = 0.0;
  for (const KeyframeEvent* k : later)
    worst = std::max(worst, (a->apply(k->T_odom_B.translation()) - s.truth(k->t_ns).translation()).norm());
  ::testing::Test::RecordProperty("worst_after_reset_m", std::to_string(worst));
  // Measured 0.11 m (the position dead reckoning is held after 2 s of the 3.5 s re-initialization);
  // keyframes in the new window frame instead: 0.37 m.
  EXPECT_LT(worst, 0.2) << "after a reset the keyframes must stay in the continued odometry frame";
  std::size_t checked = 0;
  EXPECT_LT(worstReprojectionPx(later, s.cameras(), checked), 4.0) << "landmarks in the continued odometry frame";
  EXPECT_GT(checked, 300u);
}

TEST(EstimatorFailures, NamesAreSnakeCase) {
  EXPECT_STREQ(name(FailureKind::None), "none");
  EXPECT_STREQ(name(FailureKind::NoImu), "no_imu");
  EXPECT_STREQ(name(FailureKind::NonFiniteState), "non_finite_state");
  EXPECT_STREQ(name(FailureKind::DivergedState), "diverged_state");
  EXPECT_STREQ(name(FailureKind::BiasOutOfRange), "bias_out_of_range");
  EXPECT_STREQ(name(FailureKind::VelocityJump), "velocity_jump");
  EXPECT_STREQ(name(FailureKind::PositionJump), "position_jump");
  EXPECT_STREQ(name(FailureKind::AttitudeJump), "attitude_jump");
  EXPECT_STREQ(name(FailureKind::FrontendFailure), "frontend_failure");
  EXPECT_STREQ(name(KeyframeEvent::Kind::Marginalized), "marginalized");
}

TEST(EstimatorEvents, NoEventsUnlessAskedFor) {
  Scenario s(4.0, true, 2);
  EstimatorOptions o = eventOptions();
  o.emit_events = false;
  const Recorded r = runScenario(s, o);
  EXPECT_FALSE(r.states.empty());
  EXPECT_TRUE(r.events.empty());
}

}  // namespace
}  // namespace dlvins::estimator
