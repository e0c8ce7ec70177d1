#pragma once
/// \file
/// A feature-level simulation for estimator tests (the covariance-weighting oracle of issue 20):
/// the hand-held spline of the simulator with its synthesized IMU, random landmarks seen from the
/// path, each projected through the spline's pose and the camera model (EuRoC's rig), and a
/// tracker stand-in (tracks continue while visible in cam0, are never reused once lost, refill up
/// to 150). Pixel noise is drawn per keypoint and frame from its own random anisotropic covariance
/// (axis sigma, aspect ratio and orientation random), and that covariance, times
/// `given_covariance_scale`, is attached to the FeatureFrame as a front-end's covariance head
/// would. The rendered-image simulator is not used: its features would have unknown noise.

#include <map>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/packets.h"
#include "dlvins/core/se3.h"
#include "dlvins/frontend/feature_frame.h"
#include "dlvins/sim/imu_synthesizer.h"
#include "dlvins/sim/motion_profile.h"

namespace dlvins::testing {

struct FeatureSimOptions {
  double duration_s = 20.0;  ///< of the hand-held motion [s]
  double frame_rate_hz = 20.0;
  bool stereo = true;
  std::uint64_t seed = 1;
  double min_sigma_px = 0.3;  ///< the major axis' sigma is log-uniform in [min, max] [px]
  double max_sigma_px = 2.5;
  double max_aspect = 6.0;  ///< major / minor sigma, uniform in [1, max_aspect]
  /// The covariance attached to each keypoint is this times the one its noise was drawn from.
  double given_covariance_scale = 1.0;
  bool attach_covariances = true;
};

class FeatureSimulation {
 public:
  explicit FeatureSimulation(const FeatureSimOptions& options);

  /// Image stamps, from 0.1 s after the start to 0.05 s before the end.
  std::vector<Timestamp> frameTimes() const;
  /// IMU samples in (from, to].
  std::vector<ImuSample> imu(Timestamp from, Timestamp to) const;
  /// The features of the frame at `t` (call in time order).
  frontend::FeatureFrame track(Timestamp t, std::uint64_t seq);

  SE3 truth(Timestamp t) const { return motion_.spline.pose(t); }
  const std::vector<camera::CameraCalibration>& cameras() const { return cameras_; }
  /// RMS noise per axis of the covariance distribution, sqrt(E[trace / 2]) [px] (Monte Carlo):
  /// the sigma an isotropic weighting would best use.
  double rmsSigmaPx() const { return rms_sigma_px_; }

 private:
  std::optional<Eigen::Vector2d> pixel(std::size_t c, const SE3& T_W_B, std::size_t id) const;
  Eigen::Matrix2d randomCovariance();

  FeatureSimOptions options_;
  std::mt19937_64 rng_;
  sim::Motion motion_;
  sim::ImuSequence imu_;
  std::vector<camera::CameraCalibration> cameras_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<bool> used_;
  std::vector<std::size_t> active_;
  std::map<std::uint64_t, Eigen::Vector2d> last_[2];
  Timestamp last_t_ = 0;
  double rms_sigma_px_ = 0.0;
};

}  // namespace dlvins::testing
