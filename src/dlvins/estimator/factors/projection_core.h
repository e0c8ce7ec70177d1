#pragma once
/// \file
/// Shared geometry of the reprojection factors: a landmark with inverse depth along its
/// normalized bearing in the anchor camera (camera a of frame i) reprojected into camera c of
/// frame j, on the normalized plane, and its Jacobians w.r.t. every tangent parameter.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dlvins/estimator/factors/projection_factor.h"

namespace dlvins::estimator::detail {

struct Pose {
  Eigen::Vector3d p;
  Eigen::Quaterniond q;
};

inline Pose readPose(const double* block) {
  return {Eigen::Map<const Eigen::Vector3d>(block), Eigen::Map<const Eigen::Quaterniond>(block + 3)};
}

/// Tangent Jacobians of the 2-d residual (rows) w.r.t. [dp, dtheta] of each pose-like block.
struct ProjectionJacobians {
  Eigen::Matrix<double, 2, 6> pose_i, pose_j, ex_anchor, ex_observer;
  Eigen::Vector2d inverse_depth, td;
};

/// Residual S * (proj(p_cj) - x_j(td)) with the square-root information S (2x2: isotropic, or
/// from the observation's covariance); fills `J` when non-null.
Eigen::Vector2d projectLandmark(const Pose& body_i, const Pose& body_j, const Pose& ex_anchor, const Pose& ex_observer,
                                double inverse_depth, double td, const PlaneObservation& obs_i,
                                const PlaneObservation& obs_j, const Eigen::Matrix2d& sqrt_info,
                                ProjectionJacobians* J);

/// d(residual before weighting)/d(anchor's normalized xy), 2x2, at these states: how the anchor
/// observation's own noise enters a residual (the time-offset shift is left out).
Eigen::Matrix2d anchorJacobian(const Pose& body_i, const Pose& body_j, const Pose& ex_anchor, const Pose& ex_observer,
                               double inverse_depth, const PlaneObservation& obs_i);

}  // namespace dlvins::estimator::detail
