#pragma once
/// \file
/// The stereo gate: a cam0-cam1 correspondence is kept only when calibrated geometry supports it.
/// Negligible disparity (rays nearly parallel) is dropped, the point is triangulated with the
/// extrinsics, its depth must be positive and inside a range, and its reprojection error at most
/// a bound in both views.
///
/// Checks, in this order (the verdict names the first that fails):
///  1. both pixels unproject through their camera models (else Reprojection: a pixel outside the
///     model's domain cannot be reprojected within any bound);
///  2. the angle between the cam0 ray and the cam1 ray expressed in cam0, times kVirtualFocalPx,
///     is at least min_disparity_px (else NoDisparity: at infinity or nearly so);
///  3. the rays meet in front of both cameras (midpoint triangulation, then two Gauss-Newton steps
///     on the reprojection error in both views), depth in cam0 in [min_depth_m, max_depth_m] and
///     positive in cam1 (else Depth);
///  4. the reprojection error through each camera's project() is at most max_reprojection_px in
///     both views (else Reprojection).
/// A pixel error along the epipolar line only moves the depth; one across it is shared between the
/// two views (a 3 px cross-epipolar error leaves about 1.5 px in each).

#include <memory>

#include <Eigen/Core>

#include "dlvins/camera/camera_model.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::frontend {

/// Keys `stereo.*`.
struct StereoGateOptions {
  /// Rays closer than this (their angle [rad] x kVirtualFocalPx) are not triangulated [px].
  double min_disparity_px = 0.5;
  double min_depth_m = 0.1;          ///< nearest depth in cam0 kept [m]
  double max_depth_m = 60.0;         ///< farthest depth in cam0 kept [m]
  double max_reprojection_px = 1.5;  ///< in both views [px of each camera]
};
void describeOptions(config::OptionScope& scope, StereoGateOptions& options);

enum class StereoVerdict { Kept, NoDisparity, Depth, Reprojection };

class StereoGate {
 public:
  /// cam0 and cam1 of a rig (T_B_C of each gives the extrinsics).
  StereoGate(const camera::CameraCalibration& cam0, const camera::CameraCalibration& cam1,
             const StereoGateOptions& options);
  /// `px0` in cam0, `px1` in cam1 (distorted pixels, (0,0) = centre of the top-left pixel).
  /// Under 1 us per pair (measured 0.6-0.9 us on EuRoC radtan, 2-core box); const, thread-safe.
  StereoVerdict check(const Eigen::Vector2d& px0, const Eigen::Vector2d& px1) const;

 private:
  std::shared_ptr<const camera::CameraModel> model0_, model1_;
  Eigen::Matrix3d R_C0_C1_, R_C1_C0_;
  Eigen::Vector3d t_C0_C1_, t_C1_C0_;  ///< [m]
  StereoGateOptions options_;
};

/// Short name of a verdict ("kept", "no_disparity", "depth", "reprojection") for logs and stats.
const char* toString(StereoVerdict verdict);

}  // namespace dlvins::frontend
