#pragma once
/// \file
/// The sliding-window visual-inertial estimator (VINS-Fusion's design, written anew): keyframe
/// states p, q, v, b_a, b_g; IMU factors between consecutive frames; reprojection factors of the
/// window's landmarks (inverse depth in their anchor frame); a marginalization prior; stereo
/// initialization (gravity from the accelerometer, PnP on stereo landmarks, gyro bias);
/// marginalization of the oldest frame after a keyframe, of the second-newest otherwise.
/// Stereo (cam0 + cam1) or mono (cam0 only: initialization by monocular SfM and visual-inertial
/// alignment with scale).

#include <cstddef>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/imu_params.h"
#include "dlvins/core/packets.h"
#include "dlvins/estimator/estimator_events.h"
#include "dlvins/estimator/estimator_failure.h"
#include "dlvins/estimator/feature_manager.h"
#include "dlvins/estimator/marginalization/marginalization.h"
#include "dlvins/estimator/online_gain.h"
#include "dlvins/frontend/feature_frame.h"
#include "dlvins/imu/preintegration.h"
#include "dlvins/init/mono_sfm.h"
#include "dlvins/init/visual_inertial_alignment.h"

namespace dlvins::estimator {

struct EstimatorOptions {
  int window_size = 10;               ///< keyframes besides the newest frame
  double pixel_sigma = 1.5;           ///< reprojection noise [px on the virtual focal, kVirtualFocalPx]
  double huber_threshold = 1.0;       ///< scale of the robust loss on whitened reprojection residuals
  std::string robust_loss = "huber";  ///< huber | cauchy (VINS-Fusion's choice)
  int max_iterations = 8;             ///< per solve
  double max_solver_time_s = 0.04;    ///< per solve [s]; 0 = none (runs repeat exactly)
  /// A solve stops when the cost changes by less than this fraction. Ceres's default is 1e-6; the
  /// window is solved again at every frame, and 1e-4 halves the iterations (clip mono 4.3 -> 2.0,
  /// solve 17.1 -> 10.2 ms; stereo 4.7 -> 2.3, 19.9 -> 10.4 ms) at the same accuracy: clip ATE
  /// 0.005511 -> 0.005512 m (mono), 0.005400 -> 0.005394 m (stereo); 60 s simulations, two
  /// seeds, both modes: within 0.02 % of path of the 1e-6 figures, no reset.
  double function_tolerance = 1e-4;
  double outlier_threshold_px = 3.0;  ///< mean reprojection error that removes a landmark
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
  imu::PreintegrationOptions imu;
  FeatureManagerOptions features;
  int min_pnp_points = 15;
  /// After initialization, the frame before the newest becomes a keyframe when its IMU interval
  /// (the frames dropped since the last keyframe) reaches this long [s]; 0 = parallax only.
  /// Off while estimate_extrinsics is on.
  double max_keyframe_interval_s = 0.5;
  /// Landmarks without a stereo observation enter the optimization once seen in this many frames.
  int min_track_observations = 2;
  init::SfmOptions sfm;  ///< mono initialization
  /// Mono: after a failed initialization, the next attempt waits this long [s]; 0 = every frame.
  /// Each attempt runs a bundle adjustment of the window (about 60-100 ms here). VINS-Fusion's
  /// 0.1 s saves 0.45 s of the real clip's 1.3 s before initialization, but on the simulated
  /// hand-held start it skipped the window that initializes best: gravity 1.8 deg off (< 1 with 0).
  double init_retry_interval_s = 0.0;
  init::AlignmentOptions alignment;  ///< visual-inertial alignment (gravity magnitude from `gravity`)
  /// Estimate the camera-IMU extrinsics T_B_C (both cameras) online.
  bool estimate_extrinsics = false;
  /// Estimate the camera-IMU time offset td online (image stamp + td = IMU time), VINS-Fusion's
  /// way: each frame's IMU interval ends at its image stamp + the td estimate of that moment, and
  /// the reprojection factors move each observation by -(td - td_at_frame) * feature velocity.
  bool estimate_td = false;
  /// Initial (or, without estimate_td, fixed) camera-IMU time offset [s].
  double td = 0.0;
  /// td stays fixed in a solve whose observations move slower than this on average: without
  /// image motion td is unobservable and would wander [px/s on the virtual focal].
  double td_min_image_speed_px_s = 20.0;
  /// Prior on the accelerometer bias of the first window after initialization [m/s^2], 0 = none.
  double accel_bias_prior_sigma = 0.0;
  /// Failure detection: these trigger a reset and a new initialization.
  double max_accel_bias = 2.5, max_gyro_bias = 1.0;  ///< [m/s^2], [rad/s]
  double max_velocity_jump_mps = 5.0;   ///< change of the newest velocity between frames [m/s]
  double max_position_jump_m = 5.0;     ///< change of the newest position between frames [m]
  double max_rotation_jump_deg = 50.0;  ///< change of the newest attitude between frames [deg]
  int min_tracked_landmarks = 5;        ///< landmarks with depth seen in the newest frame
  /// Queue events (estimator_events.h) for takeEvents(). Off: none are built, no cost.
  bool emit_events = false;
  /// Keypoint covariance weighting of the visual factors (keys estimator.covariance_*).
  CovarianceWeightingOptions covariance;
};

/// What the estimator did with one frame (estimator_metrics.csv).
struct EstimatorMetrics {
  Timestamp t_ns = 0;            ///< image stamp
  bool initialized = false;
  bool keyframe = false;         ///< the frame before the newest stays in the window
  int window_frames = 0;
  int landmarks = 0;             ///< in the optimization
  int tracked_landmarks = 0;     ///< with depth, observed in the newest frame
  int residual_blocks = 0;
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;
  double solve_ms = 0.0, marginalization_ms = 0.0;
  double parallax_px = 0.0;      ///< average parallax of the keyframe decision
  double speed_mps = 0.0;
  Eigen::Vector3d ba = Eigen::Vector3d::Zero(), bg = Eigen::Vector3d::Zero();
  double td_s = 0.0;             ///< time offset estimate after this frame's solve [s]
  double covariance_gain = 0.0;  ///< lambda the next solve uses (0 when covariance weighting is off)
};

/// What the estimator holds at the moment (Estimator::footprint()): every count is bounded by the
/// window and the IMU rate, not by the length of the run.
struct EstimatorFootprint {
  std::size_t window_frames = 0;
  std::size_t landmarks = 0;              ///< in the feature manager, triangulated or not
  std::size_t observations = 0;           ///< over all landmarks
  std::size_t imu_buffered = 0;           ///< samples waiting for the next frame
  std::size_t preintegrated_samples = 0;  ///< held by the window's preintegrations
  std::size_t prior_blocks = 0;           ///< parameter blocks the marginalization prior constrains
  std::size_t prior_terms = 0;            ///< residual terms the prior still holds (released: 0)
  std::size_t events = 0;                 ///< queued for takeEvents()
};

class Estimator {
 public:
  Estimator(std::vector<camera::CameraCalibration> cameras, const ImuNoise& noise, const EstimatorOptions& options = {});
  ~Estimator();

  void addImu(const ImuSample& sample);
  /// Whether the IMU added so far reaches the IMU time of an image stamped `image_t_ns` (stamp +
  /// the current td): a frame should wait for that before addFrame (VINS-Fusion waits as well).
  bool imuReaches(Timestamp image_t_ns) const;
  /// Processes a frame; returns the newest state once initialized (poses in the odometry frame,
  /// and corrected by the drift correction: see estimator_events.h). After a reset the estimates
  /// continue from the last one published, bridged by IMU dead reckoning (position over at most
  /// 2 s of the gap), not from a new origin. Its IMU interval ends at the
  /// stamp + td, or at the newest IMU sample when the IMU does not reach that far (the frame then
  /// takes the td that this amounts to).
  std::optional<StateEstimate> addFrame(const frontend::FeatureFrame& features);

  /// A fault in the data (not the estimator's): the window is cleared for a new initialization
  /// as by a reset, but not counted in resets(). `bridge_with_imu` false (an IMU gap, a clock
  /// jump): the IMU buffered so far is dropped and nothing is dead-reckoned across the fault, so
  /// the next estimate is placed at the last published pose (held: attitude, position; yaw and
  /// translation re-anchored there). true (a camera gap, the IMU intact): placed by dead reckoning
  /// over the IMU across it, as after a reset. `t_ns`: the stamp of the fault.
  void restartAfterDataFault(Timestamp t_ns, const std::string& why, bool bridge_with_imu);

  bool initialized() const { return initialized_; }
  /// Cameras the estimator uses (1 mono, 2 stereo).
  std::size_t cameraCount() const { return cameras_.size(); }
  /// Current T_B_C of camera c (the calibration, or its online estimate).
  SE3 extrinsics(int c) const;
  /// Current camera-IMU time offset estimate [s] (image time + td = IMU time).
  double timeOffset() const { return td_; }
  int resets() const { return resets_; }
  /// Metric scale of the visual structure at the last mono initialization (1 in stereo).
  double initializationScale() const { return init_scale_; }
  /// The message of the last reset, or the front-end's failure text of a later tracked frame
  /// ("" before any): the text summary.json has always held.
  const std::string& lastFailure() const { return last_failure_.detail; }
  /// The typed reason of lastFailure() (FailureKind::None before any).
  FailureKind lastFailureKind() const { return last_failure_.kind; }
  const Failure& lastFailureInfo() const { return last_failure_; }

  /// The events since the last call, oldest first (empty unless EstimatorOptions::emit_events).
  /// Call from the thread that calls addFrame. Per addFrame, in this order: KeyframeEvent
  /// Discarded and ResetEvent (a reset); StateEvent; KeyframeEvent Marginalized; KeyframeEvent
  /// Entered.
  std::vector<EstimatorEvent> takeEvents();
  /// The FeatureFrame seq of every frame in the window, oldest first (only with emit_events):
  /// the frames a later keyframe event may still name.
  std::vector<std::uint64_t> windowSeqs() const;
  /// Sets T_W_odom, the pose of the odometry frame in the corrected world frame W (from a loop
  /// closer). From the next addFrame on, states and events carry T_W_B = T_W_odom * T_odom_B; the
  /// estimator's own solve and T_odom_B do not change. Thread-safe: may be called from any thread.
  void setDriftCorrection(const SE3& T_W_odom);
  /// The last drift correction set (identity before any). Thread-safe.
  SE3 driftCorrection() const;
  /// Metrics of the last addFrame.
  const EstimatorMetrics& lastMetrics() const { return metrics_; }
  /// Sizes of the window, landmarks, buffers and prior (for memory checks and diagnostics).
  EstimatorFootprint footprint() const;

  /// A window frame (defined in estimator_frame.h; internal to the estimator module).
  struct Frame;

 private:
  /// Clears the window for a new initialization; `t_ns`: image stamp of the failing frame.
  void reset(Failure why, Timestamp t_ns);
  void optimize();
  void marginalizeAndSlide(bool keyframe);
  bool tryInitialize();
  bool tryInitializeMono();
  /// Initialization's common step: the gyro bias from the window's camera rotations `T_r_C` (the
  /// preintegrations are re-integrated with it), then visual-inertial alignment (`aligned`, empty
  /// when degenerate). False when the bias is implausible.
  bool alignWindow(const std::vector<SE3>& T_r_C, Eigen::Vector3d& bg, std::optional<init::AlignmentResult>& aligned);
  void dropOldestBeforeInit();
  void startBiasPrior();
  bool stereo() const { return cameras_.size() > 1; }
  std::optional<init::AlignmentResult> staticAlignment(const Eigen::Vector3d& bg) const;
  bool pnp(Frame& frame);
  std::vector<SE3> cameraPoses() const;
  void removeOutliers();
  /// Online covariance gain: the window's variance-component statistic after a solve (online_gain.h).
  void updateCovarianceGain();
  /// Why the newest state is not trustworthy, or kind None (stateFailureReason, jumps, too few tracks).
  Failure failureReason() const;
  /// Non-finite or diverged window states, biases out of range; kind None when fine.
  Failure stateFailureReason() const;
  SE3 poseOf(const Frame& f) const;
  std::vector<ImuSample> takeImuUntil(Timestamp t);
  // Events (estimator_events.cpp).
  KeyframeEvent keyframeEvent(std::size_t k, KeyframeEvent::Kind kind) const;
  void emitPublished(const StateEstimate& state);  ///< StateEvent; remembers the published window poses
  void emitBeforeSlide(bool keyframe);             ///< the oldest leaves (when the slide marginalizes it)
  void emitAfterSlide();                           ///< frames that became keyframes enter
  void emitReset(Timestamp t_ns);                  ///< Discarded keyframes, then the ResetEvent

  std::vector<camera::CameraCalibration> cameras_;
  EstimatorOptions options_;
  std::deque<std::unique_ptr<Frame>> window_;
  FeatureManager features_;
  std::vector<ImuSample> imu_buffer_;
  std::shared_ptr<Marginalization> prior_;
  std::shared_ptr<ceres::CostFunction> ba_prior_;  ///< on window_.front()'s b_a until it is marginalized
  double ex_[2][7];  ///< T_B_C of cam0 and cam1 as parameter blocks
  double td_ = 0.0;
  double init_scale_ = 1.0;
  std::optional<Timestamp> last_init_attempt_;  ///< mono: the frame of the last failed attempt
  bool initialized_ = false;
  int resets_ = 0;
  Failure last_failure_;
  EstimatorMetrics metrics_;
  OnlineGain covariance_gain_;
  double solve_gain_ = 1.0;  ///< the gain of the last solve, which marginalization re-evaluates with
  struct WindowState {
    SE3 T_W_B;
    Eigen::Vector3d v_W;
  };
  std::optional<WindowState> last_output_;  ///< for the jump checks (window frame W)
  std::uint64_t next_frame_id_ = 0;
  std::vector<EstimatorEvent> events_;
  mutable std::mutex drift_mutex_;
  SE3 T_W_odom_;             ///< guarded by drift_mutex_
  SE3 T_W_odom_frame_;       ///< the correction the current frame's outputs use
  // Continuity across resets: outputs are T_out_W_ * (state in W). A re-initialization starts a new
  // W (origin and yaw of its first frame); it is placed (yaw + translation, both frames gravity-
  // aligned) where IMU dead reckoning from the last published state puts the body: attitude by the
  // gyro over the whole gap, position and velocity over its first 2 s at most (held after that).
  SE3 T_out_W_;
  std::optional<StateEstimate> last_published_;  ///< in the output frame
  struct DeadReckoning {
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
    double dt = 0.0;  ///< integrated time since the last published state [s]
  } dead_reckoning_;  ///< from the last published state, in the output frame
  bool reanchor_ = false;  ///< the next output follows a reset
};

}  // namespace dlvins::estimator
