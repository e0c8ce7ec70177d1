#include "dlvins/estimator/estimator_options.h"

#include "dlvins/config/option_registry.h"

namespace dlvins {

void describeOptions(config::OptionScope& s, ImuNoise& o) {
  s.add("gyro_noise_density", o.gyro_noise_density, "[rad/s/sqrt(Hz)]").atLeast(0.0);
  s.add("gyro_random_walk", o.gyro_random_walk, "[rad/s^2/sqrt(Hz)]").atLeast(0.0);
  s.add("accel_noise_density", o.accel_noise_density, "[m/s^2/sqrt(Hz)]").atLeast(0.0);
  s.add("accel_random_walk", o.accel_random_walk, "[m/s^3/sqrt(Hz)]").atLeast(0.0);
}

}  // namespace dlvins

namespace dlvins::imu {

void describeOptions(config::OptionScope& s, PreintegrationOptions& o) {
  s.internal("noise", "the dataset's imu0 noise, or the run's imu.* overrides");
  s.add("max_accel_bias_change", o.max_accel_bias_change, "re-integrate when b_a moved further [m/s^2]")
      .greaterThan(0.0);
  s.add("max_gyro_bias_change", o.max_gyro_bias_change, "re-integrate when b_g moved further [rad/s]").greaterThan(0.0);
}

}  // namespace dlvins::imu

namespace dlvins::init {

void describeOptions(config::OptionScope& s, SfmOptions& o) {
  s.add("min_parallax_px", o.min_parallax_px, "mono init: parallax between the reference and the newest frame [px]")
      .greaterThan(0.0);
  s.add("min_correspondences", o.min_correspondences, "mono init: tracks shared by those two frames").atLeast(8);
  s.add("ransac_threshold_px", o.ransac_threshold_px, "mono init: 5-point RANSAC threshold [px]").greaterThan(0.0);
  s.add("min_inliers", o.min_inliers, "mono init: 5-point inliers needed").atLeast(5);
  s.add("min_pnp_points", o.min_pnp_points, "mono init: points a PnP needs").atLeast(4);
  s.add("max_ba_rms_px", o.max_ba_rms_px, "mono init: largest RMS reprojection error of the adjustment [px]")
      .greaterThan(0.0);
  s.add("ba_function_tolerance", o.ba_function_tolerance,
        "mono init: the adjustment stops at this relative cost change")
      .greaterThan(0.0);
}

void describeOptions(config::OptionScope& s, AlignmentOptions& o) {
  s.internal("gravity_magnitude", "|estimator.gravity|");
  s.add("refine_iterations", o.refine_iterations, "gravity refinement iterations").atLeast(0);
  s.add("min_scale", o.min_scale, "a smaller scale means the alignment failed").greaterThan(0.0);
  s.add("estimate_accel_bias", o.estimate_accel_bias, "estimate b_a in the initial alignment");
  s.add("max_accel_bias", o.max_accel_bias, "a larger b_a means the alignment failed [m/s^2]").greaterThan(0.0);
  s.add("accel_bias_prior_sigma", o.accel_bias_prior_sigma, "zero-mean prior on that b_a [m/s^2]").greaterThan(0.0);
}

}  // namespace dlvins::init

namespace dlvins::estimator {

void describeOptions(config::OptionScope& s, FeatureManagerOptions& o) {
  s.add("min_parallax_px", o.min_parallax_px, "average parallax that makes a keyframe [px on the virtual focal]")
      .greaterThan(0.0);
  s.add("min_tracked_for_keyframe", o.min_tracked_for_keyframe, "fewer continued tracks also make a keyframe")
      .atLeast(0);
  s.add("min_depth_m", o.min_depth_m, "nearer triangulations are rejected [m]").greaterThan(0.0);
  s.add("max_depth_m", o.max_depth_m, "farther triangulations are rejected [m]").greaterThan(0.0);
  s.check("max_depth_m", [&o] { return o.max_depth_m > o.min_depth_m ? "" : "must be greater than min_depth_m"; });
}

void describeOptions(config::OptionScope& s, CovarianceWeightingOptions& o) {
  s.add("covariance_weighting", o.covariance_weighting,
        "weight visual residuals by the keypoints' pixel covariances (when the front-end gives them)");
  s.add("covariance_gain", o.covariance_gain, "lambda in Sigma_eff^-1 = lambda Sigma_n^-1 (online: its start value)")
      .greaterThan(0.0);
  s.add("covariance_gain_mode", o.covariance_gain_mode,
        "fixed: lambda = covariance_gain; online: lambda by variance-component estimation over the window")
      .oneOf({"fixed", "online"});
  s.add("covariance_min_eigenvalue_px2", o.covariance_min_eigenvalue_px2,
        "smaller eigenvalues of a pixel covariance are raised to this [px^2]")
      .greaterThan(0.0);
  s.add("covariance_anchor", o.covariance_anchor,
        "add the anchor observation's covariance, mapped into each residual (the landmark's ray is measured too)");
  s.add("covariance_floor_px2", o.covariance_floor_px2, "isotropic term added to every pixel covariance [px^2]")
      .atLeast(0.0);
  s.add("covariance_gain_smoothing", o.covariance_gain_smoothing,
        "online: weight of one solve's estimate in the running log-average of lambda")
      .greaterThan(0.0)
      .atMost(1.0);
  s.add("covariance_gain_max_ratio", o.covariance_gain_max_ratio,
        "online: lambda stays within covariance_gain / ratio .. covariance_gain * ratio")
      .atLeast(1.0);
}

void describeOptions(config::OptionScope& s, EstimatorOptions& o) {
  s.add("window_size", o.window_size, "keyframes in the window besides the newest frame").atLeast(1);
  s.add("pixel_sigma", o.pixel_sigma, "reprojection noise [px on the virtual focal]").greaterThan(0.0);
  s.add("huber_threshold", o.huber_threshold, "robust loss scale (whitened residual)").greaterThan(0.0);
  s.add("robust_loss", o.robust_loss, "robust loss of reprojection residuals").oneOf({"huber", "cauchy"});
  s.add("max_iterations", o.max_iterations, "solver iterations per frame").atLeast(1);
  s.add("max_solver_time_s", o.max_solver_time_s, "solver time cap [s], 0 = none; --sequential runs without it")
      .atLeast(0.0);
  s.add("function_tolerance", o.function_tolerance, "a solve stops when the cost changes by less than this fraction")
      .greaterThan(0.0);
  s.add("outlier_threshold_px", o.outlier_threshold_px, "mean reprojection error that removes a landmark [px]")
      .greaterThan(0.0);
  s.add("gravity", o.gravity, "gravity in the world frame [m/s^2], z up");
  s.nested("imu", o.imu);
  s.nested("features", o.features);
  s.add("min_pnp_points", o.min_pnp_points, "stereo init: points a PnP needs").atLeast(4);
  s.add("max_keyframe_interval_s", o.max_keyframe_interval_s,
        "a keyframe at least this often after initialization [s], 0 = by parallax only")
      .atLeast(0.0);
  s.add("min_track_observations", o.min_track_observations, "frames a landmark without stereo needs").atLeast(1);
  s.nested("sfm", o.sfm);
  s.add("init_retry_interval_s", o.init_retry_interval_s, "mono: wait this long after a failed initialization [s]")
      .atLeast(0.0);
  s.nested("alignment", o.alignment);
  s.add("estimate_extrinsics", o.estimate_extrinsics, "estimate the camera-IMU extrinsics T_B_C online");
  s.add("estimate_td", o.estimate_td, "estimate the camera-IMU time offset td online (image stamp + td = IMU time)");
  s.add("td", o.td, "initial (or fixed) camera-IMU time offset [s]; poses are stamped image stamp + td")
      .atLeast(-1.0)
      .atMost(1.0);
  s.add("td_min_image_speed_px_s", o.td_min_image_speed_px_s,
        "td stays fixed in a solve whose observations move slower on average [px/s]")
      .atLeast(0.0);
  s.add("accel_bias_prior_sigma", o.accel_bias_prior_sigma,
        "b_a prior on the first window after initialization [m/s^2], 0 = none")
      .atLeast(0.0);
  s.add("max_accel_bias", o.max_accel_bias, "reset above this |b_a| [m/s^2]").greaterThan(0.0);
  s.add("max_gyro_bias", o.max_gyro_bias, "reset above this |b_g| [rad/s]").greaterThan(0.0);
  s.add("max_velocity_jump_mps", o.max_velocity_jump_mps, "reset above this velocity change per frame [m/s]")
      .greaterThan(0.0);
  s.add("max_position_jump_m", o.max_position_jump_m, "reset above this position change per frame [m]")
      .greaterThan(0.0);
  s.add("max_rotation_jump_deg", o.max_rotation_jump_deg, "reset above this attitude change per frame [deg]")
      .greaterThan(0.0);
  s.add("min_tracked_landmarks", o.min_tracked_landmarks, "reset below this many tracked landmarks").atLeast(0);
  s.internal("emit_events", "set by the run when a consumer of keyframe events (a loop closer) is attached");
  s.nested("", o.covariance);
  s.check("gravity", [&o] { return o.gravity.norm() > 1.0 ? "" : "must have a magnitude above 1 m/s^2"; });
}

}  // namespace dlvins::estimator
