#pragma once
/// \file
/// Reprojection of a landmark anchored in keyframe i (inverse depth along its normalized bearing
/// there) into keyframe j, on the normalized image plane (VINS-Fusion's formulation), with the
/// camera-IMU extrinsics and the camera-IMU time offset td as parameters. The observation moves
/// with its image-plane velocity: x(td) = x - (td - td_obs) * velocity.
/// Parameter blocks: pose_i [7], pose_j [7], T_B_C [7] (all PoseManifold), inverse depth [1], td [1].

#include <ceres/sized_cost_function.h>

#include <optional>

#include <Eigen/Core>

namespace dlvins::estimator {

/// One observation on the normalized plane (z = 1) with its velocity there [1/s].
struct PlaneObservation {
  Eigen::Vector3d point = Eigen::Vector3d::UnitZ();
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();
  double td = 0.0;  ///< time offset value the observation's feature time was computed with [s]
  /// Covariance of `point` on the normalized plane (covariance_weighting.h), when the front-end
  /// supplied the keypoint's pixel covariance and weighting is on; empty otherwise.
  std::optional<Eigen::Matrix2d> covariance;
};

/// Same camera in frames i and j (VINS-Fusion's ProjectionTwoFrameOneCam).
class ProjectionFactor final : public ceres::SizedCostFunction<2, 7, 7, 7, 1, 1> {
 public:
  /// `sqrt_information`: 1 / sigma on the normalized plane, e.g. focal / 1.5 px.
  ProjectionFactor(const PlaneObservation& i, const PlaneObservation& j, double sqrt_information);
  /// `sqrt_information` S: the residual is S * r, S^T S the information of r (sqrtInformation()).
  ProjectionFactor(const PlaneObservation& i, const PlaneObservation& j, const Eigen::Matrix2d& sqrt_information);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  PlaneObservation obs_i_, obs_j_;
  Eigen::Matrix2d sqrt_info_;
};

/// Anchor camera (cam0) in frame i, another camera (cam1) in frame j. Parameter blocks: pose_i,
/// pose_j, T_B_C0, T_B_C1 [7 each], inverse depth [1], td [1].
class StereoProjectionFactor final : public ceres::SizedCostFunction<2, 7, 7, 7, 7, 1, 1> {
 public:
  StereoProjectionFactor(const PlaneObservation& i, const PlaneObservation& j, double sqrt_information);
  StereoProjectionFactor(const PlaneObservation& i, const PlaneObservation& j, const Eigen::Matrix2d& sqrt_information);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  PlaneObservation obs_i_, obs_j_;
  Eigen::Matrix2d sqrt_info_;
};

/// Anchor camera and the other camera in the same frame (the pose cancels). Parameter blocks:
/// T_B_C0, T_B_C1 [7 each], inverse depth [1], td [1].
class SameFrameStereoFactor final : public ceres::SizedCostFunction<2, 7, 7, 1, 1> {
 public:
  SameFrameStereoFactor(const PlaneObservation& cam0, const PlaneObservation& cam1, double sqrt_information);
  SameFrameStereoFactor(const PlaneObservation& cam0, const PlaneObservation& cam1,
                        const Eigen::Matrix2d& sqrt_information);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  PlaneObservation obs_0_, obs_1_;
  Eigen::Matrix2d sqrt_info_;
};

}  // namespace dlvins::estimator
