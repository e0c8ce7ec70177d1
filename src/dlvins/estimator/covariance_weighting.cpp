#include "dlvins/estimator/covariance_weighting.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace dlvins::estimator {

std::optional<Eigen::Matrix2d> normalizedCovariance(const camera::CameraModel& model, const Eigen::Vector2d& uv,
                                                    const Eigen::Matrix2d& sigma_px,
                                                    const CovarianceWeightingOptions& o) {
  if (!sigma_px.allFinite() || std::abs(sigma_px(0, 1) - sigma_px(1, 0)) > 1e-6 * (1.0 + sigma_px.norm()))
    return std::nullopt;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(0.5 * (sigma_px + sigma_px.transpose()));
  if (eig.info() != Eigen::Success || eig.eigenvalues()(0) < -1e-9 * (1.0 + eig.eigenvalues()(1))) return std::nullopt;
  const Eigen::Vector2d clamped =
      eig.eigenvalues().cwiseMax(o.covariance_min_eigenvalue_px2) + Eigen::Vector2d::Constant(o.covariance_floor_px2);
  if (!(clamped.minCoeff() > 0.0)) return std::nullopt;
  const Eigen::Matrix2d px = eig.eigenvectors() * clamped.asDiagonal() * eig.eigenvectors().transpose();
  Eigen::Vector2d xy;
  Eigen::Matrix2d J;
  if (!model.unprojectToPlane(uv, xy, &J)) return std::nullopt;
  const Eigen::Matrix2d n = J * px * J.transpose();
  if (!n.allFinite()) return std::nullopt;
  return Eigen::Matrix2d(0.5 * (n + n.transpose()));
}

Eigen::Matrix2d sqrtInformation(const std::optional<Eigen::Matrix2d>& sigma_n, double gain, double isotropic) {
  const Eigen::Matrix2d fallback = isotropic * Eigen::Matrix2d::Identity();
  if (!sigma_n || !(gain > 0.0) || !std::isfinite(gain)) return fallback;
  // The information, then its Cholesky factor L (L L^T = info): S = L^T gives S^T S = info.
  const Eigen::LLT<Eigen::Matrix2d> cov(*sigma_n);
  if (cov.info() != Eigen::Success) return fallback;
  const Eigen::Matrix2d info = gain * cov.solve(Eigen::Matrix2d::Identity());
  const Eigen::LLT<Eigen::Matrix2d> llt(0.5 * (info + info.transpose()));
  if (llt.info() != Eigen::Success) return fallback;
  const Eigen::Matrix2d S = llt.matrixU();
  return S.allFinite() ? S : fallback;
}

std::vector<std::vector<std::optional<Eigen::Matrix2d>>> normalizedCovariances(
    const std::vector<camera::CameraCalibration>& cameras, const frontend::FeatureFrame& frame,
    const CovarianceWeightingOptions& o) {
  std::vector<std::vector<std::optional<Eigen::Matrix2d>>> out(cameras.size());
  if (!o.covariance_weighting) return out;
  for (std::size_t c = 0; c < cameras.size() && c < frame.cameras.size(); ++c) {
    const auto& f = frame.cameras[c];
    out[c].resize(f.size());
    if (f.covariances.size() < f.size() || f.keypoints_px.size() < f.size() || !cameras[c].model) continue;
    for (std::size_t k = 0; k < f.size(); ++k)
      out[c][k] = normalizedCovariance(*cameras[c].model, f.keypoints_px[k], f.covariances[k].cast<double>(), o);
  }
  return out;
}

}  // namespace dlvins::estimator
