#pragma once
/// \file
/// Online estimate of the covariance gain lambda (Sigma_eff^-1 = lambda * Sigma_n^-1) by
/// variance-component estimation over the sliding window: with independent observations whose
/// covariances are right up to one common factor 1/lambda, the squared residuals whitened by the
/// given covariances sum to (redundancy) / lambda in expectation, so lambda_hat = redundancy /
/// chi2. The reprojection factors cannot give that statistic directly: each residual also
/// carries the noise of its landmark's anchor observation (a fixed ray), so residuals are
/// correlated and the anchor's own residual is zero. Each landmark is therefore re-triangulated
/// as a free 3-d point from all its observations (window poses fixed, weights Sigma_n^-1, Gauss-
/// Newton): chi2 over every observation, including the anchor, with redundancy 2 k - 3 for k
/// observations. The poses' own fit is neglected (6 per frame against thousands of residuals).
/// Solves are averaged in the log domain.

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/se3.h"
#include "dlvins/estimator/covariance_weighting.h"

namespace dlvins::estimator {

/// One landmark's observations for the statistic: camera poses, normalized points, covariances.
struct PointObservations {
  std::vector<SE3> T_W_C;
  std::vector<Eigen::Vector2d> xy;
  std::vector<Eigen::Matrix2d> sigma_n;
};

/// Re-triangulates `p_W` (refined in place from its start value) and returns the chi2 of all its
/// observations whitened by their covariances (gain 1); nullopt when fewer than 3 observations or
/// a point behind a camera.
std::optional<double> pointChi2(const PointObservations& obs, Eigen::Vector3d& p_W);

class OnlineGain {
 public:
  explicit OnlineGain(const CovarianceWeightingOptions& options)
      : options_(options), lambda_(options.covariance_gain) {}

  /// The gain the next solve uses: covariance_gain in fixed mode, the running estimate online.
  double value() const { return options_.online() ? lambda_ : options_.covariance_gain; }
  /// One solve's statistic (sum of whitened squared residuals at gain 1 and its redundancy):
  /// lambda_hat = redundancy / chi2 enters the running average. Ignored with less than 10
  /// degrees of freedom or a non-positive chi2.
  void update(double chi2, double redundancy);
  /// The last solve's lambda_hat before averaging (nullopt before any).
  std::optional<double> lastEstimate() const { return last_; }

 private:
  CovarianceWeightingOptions options_;
  double lambda_;
  std::optional<double> last_;
};

}  // namespace dlvins::estimator
