#include "dlvins/estimator/estimator.h"
#include "dlvins/config/option_registry.h"
#include "dlvins/estimator/estimator_options.h"
#include "dlvins/core/virtual_focal.h"
#include "dlvins/estimator/estimator_frame.h"
#include "dlvins/estimator/factors/bias_prior_factor.h"
#include "dlvins/estimator/pose_manifold.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/init/visual_inertial_alignment.h"

namespace dlvins::estimator {

namespace {

/// Dead reckoning across a reset integrates position over this much of the gap at most [s].
constexpr double kDeadReckoningHorizonS = 2.0;

ImuSample interpolate(const ImuSample& a, const ImuSample& b, Timestamp t) {
  const double alpha = b.t_ns == a.t_ns ? 0.0 : static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  ImuSample s;
  s.t_ns = t;
  s.gyr = (1 - alpha) * a.gyr + alpha * b.gyr;
  s.acc = (1 - alpha) * a.acc + alpha * b.acc;
  return s;
}
}  // namespace

Estimator::Estimator(std::vector<camera::CameraCalibration> cameras, const ImuNoise& noise,
                     const EstimatorOptions& options)
    : cameras_(std::move(cameras)),
      options_(options),
      features_(options.features),
      td_(options.td),
      covariance_gain_(options.covariance),
      solve_gain_(options.covariance.covariance_gain) {
  if (cameras_.empty()) throw InputError("the estimator needs at least one camera", {"", 0, "mode"});
  // The same checks as a run's start-up validation, for library users (InputError naming the key).
  config::validateOptions("estimator", options_);
  options_.imu.noise = noise;
  for (int c = 0; c < 2; ++c) {
    // Mono: the second block mirrors cam0 and stays out of the problem.
    const SE3& T = cameras_[std::min<std::size_t>(static_cast<std::size_t>(c), cameras_.size() - 1)].T_B_C;
    writePoseBlock(ex_[c], T.quaternion(), T.translation());
  }
}

Estimator::~Estimator() = default;

SE3 Estimator::extrinsics(int c) const {
  const double* e = ex_[c];
  return SE3(Eigen::Map<const Eigen::Quaterniond>(e + 3), Eigen::Map<const Eigen::Vector3d>(e));
}

EstimatorFootprint Estimator::footprint() const {
  EstimatorFootprint f;
  f.window_frames = window_.size();
  f.landmarks = features_.landmarks().size();
  for (const auto& [id, l] : features_.landmarks()) f.observations += l.observations.size();
  f.imu_buffered = imu_buffer_.size();
  for (const auto& frame : window_)
    if (frame->pre) f.preintegrated_samples += frame->pre->samples().size();
  if (prior_) {
    f.prior_blocks = prior_->keptBlocks().size();
    f.prior_terms = prior_->pendingTerms();
  }
  f.events = events_.size();
  return f;
}

void Estimator::addImu(const ImuSample& sample) { imu_buffer_.push_back(sample); }

bool Estimator::imuReaches(Timestamp image_t_ns) const {
  return !imu_buffer_.empty() && imu_buffer_.back().t_ns >= image_t_ns + fromSeconds(td_);
}

std::vector<ImuSample> Estimator::takeImuUntil(Timestamp t) {
  // Samples with stamp <= t, plus one interpolated at t; the sample after t stays for next time
  // (and an interpolated copy at t starts the next interval).
  std::vector<ImuSample> out;
  std::size_t k = 0;
  while (k < imu_buffer_.size() && imu_buffer_[k].t_ns <= t) out.push_back(imu_buffer_[k++]);
  if (k < imu_buffer_.size() && !out.empty() && out.back().t_ns < t) {
    const ImuSample at = interpolate(out.back(), imu_buffer_[k], t);
    out.push_back(at);
    imu_buffer_.erase(imu_buffer_.begin(), imu_buffer_.begin() + static_cast<long>(k));
    imu_buffer_.insert(imu_buffer_.begin(), at);
  } else {
    imu_buffer_.erase(imu_buffer_.begin(), imu_buffer_.begin() + static_cast<long>(k));
    if (!out.empty()) imu_buffer_.insert(imu_buffer_.begin(), out.back());
  }
  return out;
}

SE3 Estimator::poseOf(const Frame& f) const {
  return SE3(Eigen::Map<const Eigen::Quaterniond>(f.pose + 3), Eigen::Map<const Eigen::Vector3d>(f.pose));
}

std::vector<SE3> Estimator::cameraPoses() const {
  std::vector<SE3> out;
  for (const auto& f : window_) out.push_back(poseOf(*f) * cameras_[0].T_B_C);
  return out;
}

void Estimator::reset(Failure why, Timestamp t_ns) {
  last_failure_ = std::move(why);
  ++resets_;
  emitReset(t_ns);
  window_.clear();
  features_ = FeatureManager(options_.features);
  prior_.reset();
  ba_prior_.reset();
  last_output_.reset();
  reanchor_ = last_published_.has_value();
  initialized_ = false;
  last_init_attempt_.reset();
  td_ = options_.td;  // as VINS-Fusion: a failure may come from a wrong estimate
}

void Estimator::restartAfterDataFault(Timestamp t_ns, const std::string& why, bool bridge_with_imu) {
  const int resets = resets_;
  reset({FailureKind::DataFault, why}, t_ns);
  resets_ = resets;  // the data's fault, not the estimator's
  if (bridge_with_imu) return;
  imu_buffer_.clear();
  // Position held where it was last published (the motion across the fault is unknown); the
  // attitude goes on with the gyro samples after it.
  dead_reckoning_.v.setZero();
  dead_reckoning_.dt = kDeadReckoningHorizonS;
}

Failure Estimator::stateFailureReason() const {
  // Also checked on the frame of an initialization, which has no previous output to compare with.
  for (const auto& f : window_) {
    if (!f->p().allFinite() || !f->v().allFinite() || !f->q().coeffs().allFinite() || !f->ba().allFinite() ||
        !f->bg().allFinite())
      return {FailureKind::NonFiniteState, "non-finite state"};
    // Far beyond any platform's speed or range: a diverged solve (seen as 1e19 m after a bad start).
    if (f->v().norm() > 1e3 || f->p().norm() > 1e7)
      return {FailureKind::DivergedState, fmt::format("diverged state (|v| {:.3g} m/s)", f->v().norm())};
  }
  const Frame& newest = *window_.back();
  if (newest.ba().norm() > options_.max_accel_bias || newest.bg().norm() > options_.max_gyro_bias)
    return {FailureKind::BiasOutOfRange, fmt::format("bias estimate out of range (|ba| {:.2f}, |bg| {:.3f})",
                                                     newest.ba().norm(), newest.bg().norm())};
  return {};
}

Failure Estimator::failureReason() const {
  const Frame& newest = *window_.back();
  if (Failure why = stateFailureReason(); why) return why;
  if (metrics_.tracked_landmarks < options_.min_tracked_landmarks)
    return {FailureKind::TooFewLandmarks, fmt::format("too few tracked landmarks ({})", metrics_.tracked_landmarks)};
  if (last_output_) {
    const double dv = (Eigen::Vector3d(newest.v()) - last_output_->v_W).norm();
    if (dv > options_.max_velocity_jump_mps)
      return {FailureKind::VelocityJump, fmt::format("velocity jump of {:.2f} m/s", dv)};
    const double dp = (Eigen::Vector3d(newest.p()) - last_output_->T_W_B.translation()).norm();
    if (dp > options_.max_position_jump_m)
      return {FailureKind::PositionJump, fmt::format("position jump of {:.2f} m", dp)};
    const double dq = so3::angle(last_output_->T_W_B.quaternion().conjugate() * Eigen::Quaterniond(newest.q())) * 180.0 / M_PI;
    if (dq > options_.max_rotation_jump_deg)
      return {FailureKind::AttitudeJump, fmt::format("attitude jump of {:.1f} deg", dq)};
  }
  return {};
}

std::optional<StateEstimate> Estimator::addFrame(const frontend::FeatureFrame& ff) {
  metrics_ = EstimatorMetrics{};
  metrics_.t_ns = ff.t_ns;
  // The frame's state lives at its image stamp + the current td estimate, in the IMU clock.
  auto frame = std::make_unique<Frame>();
  frame->id = next_frame_id_++;
  if (options_.emit_events) frame->features = std::make_shared<const frontend::FeatureFrame>(ff);
  frame->td = td_;
  frame->t = ff.t_ns + fromSeconds(td_);
  const std::vector<ImuSample> imu = takeImuUntil(frame->t);
  if (last_published_) {
    // Dead reckoning from the last published state (bridges a reset's gap), mid-point rule.
    DeadReckoning& d = dead_reckoning_;
    for (std::size_t k = 1; k < imu.size(); ++k) {
      const double dt = toSeconds(imu[k].t_ns - imu[k - 1].t_ns);
      const Eigen::Quaterniond q0 = d.q;
      d.q = (d.q * so3::expQuat((0.5 * (imu[k].gyr + imu[k - 1].gyr) - last_published_->bg) * dt)).normalized();
      if (d.dt >= kDeadReckoningHorizonS) continue;  // held beyond: the double integral drifts quadratically
      const Eigen::Vector3d a = 0.5 * (q0 * (imu[k - 1].acc - last_published_->ba) + d.q * (imu[k].acc - last_published_->ba)) +
                                options_.gravity;
      d.p += d.v * dt + 0.5 * a * dt * dt;
      d.v += a * dt;
      d.dt += dt;
    }
  }
  if (!imu.empty() && imu.back().t_ns < frame->t) {
    // The IMU stops short (end of the data): the state lives where the IMU ends.
    frame->t = imu.back().t_ns;
    frame->td = toSeconds(frame->t - ff.t_ns);
  }
  if (window_.empty()) {
    // Gravity alignment from the accelerometer (specific force points up), yaw zero.
    Eigen::Vector3d acc = Eigen::Vector3d::Zero();
    for (const auto& s : imu) acc += s.acc;
    if (imu.empty()) acc = Eigen::Vector3d(0, 0, 1);
    const Eigen::Matrix3d R0 = init::gravityAlignedRotation(-acc);
    writePoseBlock(frame->pose, Eigen::Quaterniond(R0), Eigen::Vector3d::Zero());
  } else {
    Frame& prev = *window_.back();
    if (imu.size() < 2) {
      reset({FailureKind::NoImu, "no IMU samples between frames"}, ff.t_ns);
      return std::nullopt;
    }
    frame->pre = std::make_unique<imu::Preintegration>(imu.front(), prev.ba(), prev.bg(), options_.imu);
    for (std::size_t k = 1; k < imu.size(); ++k) frame->pre->push(imu[k]);
    // Propagate the previous state through the preintegration.
    const double dt = frame->pre->dt();
    const Eigen::Quaterniond qi = prev.q();
    frame->q() = (qi * frame->pre->deltaQ()).normalized();
    frame->v() = prev.v() + options_.gravity * dt + qi * frame->pre->deltaV();
    frame->p() = prev.p() + prev.v() * dt + 0.5 * options_.gravity * dt * dt + qi * frame->pre->deltaP();
    frame->ba() = prev.ba();
    frame->bg() = prev.bg();
  }
  window_.push_back(std::move(frame));
  const int index = static_cast<int>(window_.size()) - 1;
  // The observations carry the td their frame was integrated with: the factors move them by
  // -(td - td_frame) * velocity only (first order, fine for changes of tens of milliseconds).
  bool keyframe =
      features_.addFrame(index, ff, window_.back()->td, normalizedCovariances(cameras_, ff, options_.covariance));
  // Without parallax (hovering, standing still) the dropped frames' IMU intervals would merge
  // into one ever longer preintegration; a keyframe every max_keyframe_interval_s bounds it.
  // Not while the extrinsics are estimated: at rest their translation is unobservable and the
  // extra keyframes let it wander (simulated hand-held start: 0.7 mm -> 5.6 mm, 19 cm with 1 s).
  if (!keyframe && options_.max_keyframe_interval_s > 0.0 && !options_.estimate_extrinsics && initialized_ &&
      index >= 2 && window_[index - 1]->pre && window_[index - 1]->pre->dt() >= options_.max_keyframe_interval_s)
    keyframe = true;
  metrics_.keyframe = keyframe;
  metrics_.parallax_px = features_.lastParallaxPx();
  const SE3 T_C0_C1 = cameras_[0].T_B_C.inverse() * cameras_[stereo() ? 1 : 0].T_B_C;

  const bool tracking = initialized_;  // else this frame may be the one that initializes
  if (!initialized_ && !stereo()) {
    // Mono: no metric structure before the initialization; it runs on every full window.
    if (index < options_.window_size) return std::nullopt;
    const bool attempt = !last_init_attempt_ ||
                         toSeconds(window_.back()->t - *last_init_attempt_) >= options_.init_retry_interval_s - 1e-3;
    if (attempt) last_init_attempt_ = window_.back()->t;
    if (!attempt || !tryInitializeMono()) {
      // Keep keyframes with parallax in the window, as after initialization.
      if (keyframe) {
        dropOldestBeforeInit();
      } else {
        marginalizeAndSlide(false);
      }
      return std::nullopt;
    }
  } else if (!initialized_) {
    if (index > 0) pnp(*window_.back());
    features_.triangulate(cameraPoses(), T_C0_C1);
    if (index == options_.window_size && !tryInitialize()) {
      // Not yet: drop the oldest frame and keep collecting.
      dropOldestBeforeInit();
      features_.triangulate(cameraPoses(), T_C0_C1);
      return std::nullopt;
    }
    if (!initialized_) return std::nullopt;
  } else {
    features_.triangulate(cameraPoses(), T_C0_C1);
    optimize();
    removeOutliers();
    if (Failure why = failureReason(); why) {
      reset(std::move(why), ff.t_ns);
      return std::nullopt;
    }
    if (!ff.failure.empty()) last_failure_ = {FailureKind::FrontendFailure, ff.failure};
  }
  // A tracked frame went through failureReason() above; an initializing one is checked here.
  if (Failure why = tracking ? Failure() : stateFailureReason(); why) {
    reset(std::move(why), ff.t_ns);
    return std::nullopt;
  }
  Frame& newest = *window_.back();
  const SE3 T_win_B = poseOf(newest);  // in the window frame W
  const Eigen::Vector3d v_win = newest.v();
  StateEstimate out;
  out.t_ns = newest.t;
  out.ba = newest.ba();
  out.bg = newest.bg();
  metrics_.initialized = true;
  metrics_.window_frames = static_cast<int>(window_.size());
  metrics_.speed_mps = v_win.norm();
  metrics_.ba = out.ba;
  metrics_.bg = out.bg;
  metrics_.td_s = td_;
  last_output_ = WindowState{T_win_B, v_win};
  if (reanchor_) {
    // First estimate after a reset: a yaw and a translation (both frames are gravity-aligned) put
    // it where the last published state predicts.
    const Eigen::Quaterniond q_pred = dead_reckoning_.q;
    const Eigen::Vector3d p_pred = dead_reckoning_.p;
    const Eigen::Matrix3d dR = q_pred.toRotationMatrix() * T_win_B.rotation().transpose();
    const double yaw = std::atan2(dR(1, 0) - dR(0, 1), dR(0, 0) + dR(1, 1));
    const Eigen::Quaterniond q_yaw(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    T_out_W_ = SE3(q_yaw, p_pred - q_yaw * T_win_B.translation());
    reanchor_ = false;
  }
  out.T_odom_B = T_out_W_ * T_win_B;
  out.v_odom = T_out_W_.rotation() * v_win;
  // The correction stays out of the solve: it only maps the published odometry into W.
  T_W_odom_frame_ = driftCorrection();
  out.T_W_B = T_W_odom_frame_ * out.T_odom_B;
  last_published_ = out;
  dead_reckoning_ = {out.T_odom_B.quaternion(), out.T_odom_B.translation(), out.v_odom, 0.0};
  emitPublished(out);
  if (static_cast<int>(window_.size()) == options_.window_size + 1) {
    const auto t0 = std::chrono::steady_clock::now();
    emitBeforeSlide(keyframe);
    marginalizeAndSlide(keyframe);
    metrics_.marginalization_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  emitAfterSlide();
  return out;
}

bool Estimator::pnp(Frame& frame) {
  // Pose-only Gauss-Newton on the triangulated landmarks seen in the newest frame, starting from
  // the IMU propagation; Huber-weighted.
  const int index = static_cast<int>(window_.size()) - 1;
  const std::vector<SE3> T_W_C = cameraPoses();
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Vector2d> obs;
  for (const auto& [id, l] : features_.landmarks()) {
    if (l.inverse_depth <= 0.0 || l.start_frame >= index || l.endFrame() != index) continue;
    world.push_back(T_W_C[static_cast<std::size_t>(l.start_frame)] * (l.observations.front().cam0.point / l.inverse_depth));
    obs.push_back(l.observations.back().cam0.point.head<2>());
  }
  if (static_cast<int>(world.size()) < options_.min_pnp_points) return false;
  SE3 T = T_W_C.back();
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    const Eigen::Matrix3d Rt = T.rotation().transpose();
    for (std::size_t k = 0; k < world.size(); ++k) {
      const Eigen::Vector3d pc = Rt * (world[k] - T.translation());
      if (pc.z() < 1e-3) continue;
      const Eigen::Vector2d r = pc.head<2>() / pc.z() - obs[k];
      Eigen::Matrix<double, 2, 3> dproj;
      dproj << 1 / pc.z(), 0, -pc.x() / (pc.z() * pc.z()), 0, 1 / pc.z(), -pc.y() / (pc.z() * pc.z());
      Eigen::Matrix<double, 3, 6> dpc;  // right perturbation of T_W_C: [dt, dtheta]
      dpc << -Rt, so3::hat(pc);
      const Eigen::Matrix<double, 2, 6> J = dproj * dpc;
      const double e = kVirtualFocalPx * r.norm();
      const double w = e < 1.0 ? 1.0 : 1.0 / e;
      H += w * J.transpose() * J;
      g += w * J.transpose() * r;
    }
    const Eigen::Matrix<double, 6, 1> d = -H.ldlt().solve(g);
    if (!d.allFinite()) return false;
    T = SE3(T.quaternion() * so3::expQuat(d.tail<3>()), T.translation() + d.head<3>());
    if (d.norm() < 1e-8) break;
  }
  const SE3 T_W_B = T * cameras_[0].T_B_C.inverse();
  writePoseBlock(frame.pose, T_W_B.quaternion(), T_W_B.translation());
  return true;
}

std::optional<init::AlignmentResult> Estimator::staticAlignment(const Eigen::Vector3d& bg) const {
  // A (nearly) still window does not make gravity observable against motion, but then the mean
  // specific force is gravity itself: use it when the speeds and the force spread are small.
  std::vector<Eigen::Vector3d> force;
  for (const auto& f : window_) {
    if (!f->pre) continue;
    const Eigen::Quaterniond q(f->q());
    for (const auto& s : f->pre->samples()) force.push_back(q * s.acc);
  }
  if (force.size() < 10) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& a : force) mean += a;
  mean /= static_cast<double>(force.size());
  double spread = 0.0;
  for (const auto& a : force) spread += (a - mean).squaredNorm();
  spread = std::sqrt(spread / static_cast<double>(force.size()));
  const double span = (window_.back()->p() - window_.front()->p()).norm();
  if (spread > 0.3 || span > 0.05) return std::nullopt;
  init::AlignmentResult r;
  r.gravity_r = -mean.normalized() * options_.gravity.norm();
  r.velocities_r.assign(window_.size(), Eigen::Vector3d::Zero());
  r.gyro_bias = bg;
  return r;
}

bool Estimator::alignWindow(const std::vector<SE3>& T_r_C, Eigen::Vector3d& bg,
                            std::optional<init::AlignmentResult>& aligned) {
  std::vector<init::VisualFrame> vf;
  for (std::size_t k = 0; k < window_.size(); ++k)
    vf.push_back({T_r_C[k], k + 1 < window_.size() ? window_[k + 1]->pre.get() : nullptr});
  bg = init::estimateGyroBias(vf, cameras_[0].T_B_C);
  if (!bg.allFinite() || bg.norm() > 0.3) return false;
  for (auto& f : window_)
    if (f->pre) f->pre->repropagate(Eigen::Vector3d::Zero(), bg);
  init::AlignmentOptions ao = options_.alignment;
  ao.gravity_magnitude = options_.gravity.norm();
  aligned = init::alignVisualInertial(vf, cameras_[0].T_B_C, ao);
  return true;
}

void Estimator::dropOldestBeforeInit() {
  features_.removeOldestWithoutDepth();
  window_.pop_front();
  window_.front()->pre.reset();
}

bool Estimator::tryInitialize() {
  // Stereo gives metric poses, but gravity so far comes from the accelerometer of the first frame
  // (wrong by degrees when the sensor moves). Estimate the gyro bias from the rotations,
  // re-integrate, then align: velocities, gravity, accelerometer bias (scale must come out ~1).
  Eigen::Vector3d bg;
  std::optional<init::AlignmentResult> aligned;
  if (!alignWindow(cameraPoses(), bg, aligned)) return false;
  if (!aligned || std::abs(aligned->scale - 1.0) > 0.2) aligned = staticAlignment(bg);
  if (!aligned) return false;
  if (features_.usableCount(2) < 30) return false;
  // Rotate the window so the estimated gravity points along -z (yaw unchanged to first order).
  const Eigen::Matrix3d R = init::gravityAlignedRotation(aligned->gravity_r);
  const Eigen::Quaterniond qR(R);
  for (std::size_t k = 0; k < window_.size(); ++k) {
    Frame& f = *window_[k];
    f.p() = R * f.p();
    f.q() = (qR * Eigen::Quaterniond(f.q())).normalized();
    f.v() = R * aligned->velocities_r[k];
    f.ba() = aligned->accel_bias;
    f.bg() = bg;
    if (f.pre) f.pre->repropagate(aligned->accel_bias, bg);
  }
  startBiasPrior();
  initialized_ = true;
  optimize();
  removeOutliers();
  return true;
}

void Estimator::startBiasPrior() {
  if (options_.accel_bias_prior_sigma > 0.0)
    ba_prior_ = std::make_shared<AccelBiasPriorFactor>(Eigen::Vector3d::Zero(), options_.accel_bias_prior_sigma);
}

bool Estimator::tryInitializeMono() {
  // Up-to-scale structure from the window's tracks, then gyro bias, then velocities, gravity,
  // scale and accelerometer bias by alignment; the window is then scaled and rotated to a
  // gravity-aligned world and every landmark is triangulated again with the metric poses.
  std::vector<init::SfmTrack> tracks;
  for (const auto& [id, l] : features_.landmarks()) {
    if (l.observations.size() < 2) continue;
    init::SfmTrack t;
    t.id = id;
    for (std::size_t k = 0; k < l.observations.size(); ++k)
      t.observations.emplace_back(l.start_frame + static_cast<int>(k), l.observations[k].cam0.point.head<2>());
    tracks.push_back(std::move(t));
  }
  const auto sfm = init::solveMonoSfm(tracks, static_cast<int>(window_.size()), options_.sfm);
  if (!sfm) return false;
  const SE3& T_B_C = cameras_[0].T_B_C;
  Eigen::Vector3d bg;
  std::optional<init::AlignmentResult> aligned;
  if (!alignWindow(sfm->T_r_C, bg, aligned) || !aligned) return false;
  const double s = aligned->scale;
  const Eigen::Matrix3d R = init::gravityAlignedRotation(aligned->gravity_r);
  const Eigen::Quaterniond qR(R);
  const Eigen::Quaterniond q_C_B = T_B_C.quaternion().conjugate();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < window_.size(); ++k) {
    Frame& f = *window_[k];
    const Eigen::Quaterniond q_r_B = sfm->T_r_C[k].quaternion() * q_C_B;
    const Eigen::Vector3d p_r_B = s * sfm->T_r_C[k].translation() - (q_r_B * T_B_C.translation());
    if (k == 0) origin = R * p_r_B;
    f.p() = R * p_r_B - origin;
    f.q() = (qR * q_r_B).normalized();
    f.v() = R * aligned->velocities_r[k];
    f.ba() = aligned->accel_bias;
    f.bg() = bg;
    if (f.pre) f.pre->repropagate(aligned->accel_bias, bg);
  }
  for (auto& [id, l] : features_.landmarks()) l.inverse_depth = -1.0;
  features_.triangulate(cameraPoses(), SE3());
  std::size_t with_depth = 0;
  for (const auto& [id, l] : features_.landmarks()) with_depth += l.inverse_depth > 0.0;
  if (with_depth < 30) return false;
  init_scale_ = s;
  startBiasPrior();
  initialized_ = true;
  optimize();
  removeOutliers();
  return true;
}

}  // namespace dlvins::estimator
