#include "dlvins/estimator/factors/projection_factor.h"

#include <Eigen/Geometry>

#include "dlvins/core/so3.h"
#include "dlvins/estimator/factors/projection_core.h"
#include "dlvins/estimator/pose_manifold.h"

namespace dlvins::estimator {

using Eigen::Quaterniond;
using Eigen::Vector3d;

ProjectionFactor::ProjectionFactor(const PlaneObservation& i, const PlaneObservation& j, double sqrt_information)
    : ProjectionFactor(i, j, Eigen::Matrix2d(sqrt_information * Eigen::Matrix2d::Identity())) {}

ProjectionFactor::ProjectionFactor(const PlaneObservation& i, const PlaneObservation& j,
                                   const Eigen::Matrix2d& sqrt_information)
    : obs_i_(i), obs_j_(j), sqrt_info_(sqrt_information) {}

namespace {

void writeScalar(double* out, const Eigen::Vector2d& J) {
  if (out) {
    Eigen::Map<Eigen::Vector2d> m(out);
    m = J;
  }
}

void writePose(double* out, const Eigen::Matrix<double, 2, 6>& J, const Quaterniond& q) {
  if (out) localToAmbient<2>(J, q, out);
}

}  // namespace

bool ProjectionFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const detail::Pose bi = detail::readPose(parameters[0]), bj = detail::readPose(parameters[1]);
  const detail::Pose ex = detail::readPose(parameters[2]);
  detail::ProjectionJacobians J;
  Eigen::Map<Eigen::Vector2d> r(residuals);
  r = detail::projectLandmark(
      bi, bj, ex, ex, parameters[3][0], parameters[4][0], obs_i_, obs_j_, sqrt_info_, jacobians ? &J : nullptr);
  if (!jacobians) return true;
  writePose(jacobians[0], J.pose_i, bi.q);
  writePose(jacobians[1], J.pose_j, bj.q);
  // The extrinsics appear twice (anchor and observer): their partials add up.
  writePose(jacobians[2], J.ex_anchor + J.ex_observer, ex.q);
  writeScalar(jacobians[3], J.inverse_depth);
  writeScalar(jacobians[4], J.td);
  return true;
}

StereoProjectionFactor::StereoProjectionFactor(const PlaneObservation& i, const PlaneObservation& j,
                                               double sqrt_information)
    : StereoProjectionFactor(i, j, Eigen::Matrix2d(sqrt_information * Eigen::Matrix2d::Identity())) {}

StereoProjectionFactor::StereoProjectionFactor(const PlaneObservation& i, const PlaneObservation& j,
                                               const Eigen::Matrix2d& sqrt_information)
    : obs_i_(i), obs_j_(j), sqrt_info_(sqrt_information) {}

bool StereoProjectionFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const detail::Pose bi = detail::readPose(parameters[0]), bj = detail::readPose(parameters[1]);
  const detail::Pose e0 = detail::readPose(parameters[2]), e1 = detail::readPose(parameters[3]);
  detail::ProjectionJacobians J;
  Eigen::Map<Eigen::Vector2d> r(residuals);
  r = detail::projectLandmark(
      bi, bj, e0, e1, parameters[4][0], parameters[5][0], obs_i_, obs_j_, sqrt_info_, jacobians ? &J : nullptr);
  if (!jacobians) return true;
  writePose(jacobians[0], J.pose_i, bi.q);
  writePose(jacobians[1], J.pose_j, bj.q);
  writePose(jacobians[2], J.ex_anchor, e0.q);
  writePose(jacobians[3], J.ex_observer, e1.q);
  writeScalar(jacobians[4], J.inverse_depth);
  writeScalar(jacobians[5], J.td);
  return true;
}

SameFrameStereoFactor::SameFrameStereoFactor(const PlaneObservation& cam0, const PlaneObservation& cam1,
                                             double sqrt_information)
    : SameFrameStereoFactor(cam0, cam1, Eigen::Matrix2d(sqrt_information * Eigen::Matrix2d::Identity())) {}

SameFrameStereoFactor::SameFrameStereoFactor(const PlaneObservation& cam0, const PlaneObservation& cam1,
                                             const Eigen::Matrix2d& sqrt_information)
    : obs_0_(cam0), obs_1_(cam1), sqrt_info_(sqrt_information) {}

bool SameFrameStereoFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const detail::Pose identity{Vector3d::Zero(), Quaterniond::Identity()};
  const detail::Pose e0 = detail::readPose(parameters[0]), e1 = detail::readPose(parameters[1]);
  detail::ProjectionJacobians J;
  Eigen::Map<Eigen::Vector2d> r(residuals);
  r = detail::projectLandmark(
      identity, identity, e0, e1, parameters[2][0], parameters[3][0], obs_0_, obs_1_, sqrt_info_,
      jacobians ? &J : nullptr);
  if (!jacobians) return true;
  writePose(jacobians[0], J.ex_anchor, e0.q);
  writePose(jacobians[1], J.ex_observer, e1.q);
  writeScalar(jacobians[2], J.inverse_depth);
  writeScalar(jacobians[3], J.td);
  return true;
}

}  // namespace dlvins::estimator
