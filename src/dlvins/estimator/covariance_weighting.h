#pragma once
/// \file
/// Keypoint covariance weighting of the visual factors (issue 20, the paper's appendix): a
/// keypoint's 2x2 pixel covariance (RaCo's covariance head, or any extractor that supplies one)
/// is clamped, floored, and carried to the normalized image plane through the camera model's
/// unprojection Jacobian, Sigma_n = J Sigma_px J^T with J = d(xy)/d(uv); a factor then whitens its
/// residual with L^T where L L^T = lambda * Sigma_n^-1 (Cholesky), lambda being the gain. Without a
/// covariance, or when a factorization fails, the factor keeps the isotropic weight
/// (estimator.pixel_sigma).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dlvins/camera/camera_model.h"
#include "dlvins/frontend/feature_frame.h"

namespace dlvins::estimator {

/// Options `estimator.covariance_*` (flat keys under `estimator.`).
struct CovarianceWeightingOptions {
  /// Weight each visual residual by its observation's propagated covariance (when the front-end
  /// supplies one); off = isotropic weighting by pixel_sigma for every residual.
  bool covariance_weighting = false;
  /// lambda in Sigma_eff^-1 = lambda * Sigma_n^-1 (fixed mode; the start value in online mode) [-].
  double covariance_gain = 1.0;
  /// fixed: lambda = covariance_gain; online: lambda estimated from the window's residuals after
  /// every solve (variance-component estimation, see OnlineGain) and used by the next solve.
  std::string covariance_gain_mode = "fixed";
  /// Smallest eigenvalue a pixel covariance keeps (larger ones are kept, smaller raised) [px^2]:
  /// a near-singular covariance would otherwise give one direction an unbounded weight.
  double covariance_min_eigenvalue_px2 = 0.01;
  /// Add the anchor observation's covariance, mapped into each residual by the reprojection's
  /// Jacobian at the states where the factor is built (a solve's start; marginalization's
  /// linearization point, after the solve): the landmark's ray is a noisy measurement too, and
  /// without it a precise observation of a landmark with an imprecise anchor is overweighted.
  /// Stereo 15 s simulations, ATE at gain 1, seeds 1-3: 2.3/2.1/2.5 mm without, 1.6/2.0/2.3 with.
  bool covariance_anchor = true;
  /// Isotropic floor added to every pixel covariance (e.g. the quantization of the image) [px^2];
  /// 0 = none.
  double covariance_floor_px2 = 0.0;
  /// Online mode: weight of a solve's estimate in the running (log-domain) average of lambda, in
  /// (0, 1]; 1 = no smoothing.
  double covariance_gain_smoothing = 0.2;
  /// Online mode: lambda stays within [1/covariance_gain_max_ratio, covariance_gain_max_ratio]
  /// times covariance_gain [-].
  double covariance_gain_max_ratio = 100.0;

  bool online() const { return covariance_gain_mode == "online"; }
};

/// Pixel covariance -> normalized-plane covariance for one camera.
/// Returns nullopt (isotropic fallback) when the covariance is not finite or not symmetric
/// positive semi-definite, or the model cannot unproject `uv`.
std::optional<Eigen::Matrix2d> normalizedCovariance(const camera::CameraModel& model, const Eigen::Vector2d& uv,
                                                    const Eigen::Matrix2d& sigma_px,
                                                    const CovarianceWeightingOptions& options);

/// The square-root information S (S^T S = gain * Sigma_n^-1) of a residual on the normalized
/// plane, from its observation's covariance; `isotropic` * I when `sigma_n` is empty, the gain is
/// not positive or the Cholesky factorization fails.
Eigen::Matrix2d sqrtInformation(const std::optional<Eigen::Matrix2d>& sigma_n, double gain, double isotropic);

/// Per camera c < cameras.size() and keypoint of `frame`, its normalized covariance: nullopt where
/// the camera supplies no covariances (or fewer than keypoints) or propagation failed; all empty
/// unless options.covariance_weighting.
std::vector<std::vector<std::optional<Eigen::Matrix2d>>> normalizedCovariances(
    const std::vector<camera::CameraCalibration>& cameras, const frontend::FeatureFrame& frame,
    const CovarianceWeightingOptions& options);

}  // namespace dlvins::estimator
