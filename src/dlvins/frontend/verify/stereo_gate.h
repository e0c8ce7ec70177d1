#pragma once
/// \file
/// The stereo gate: a cam0-cam1 correspondence is kept only when calibrated geometry supports it.
/// Negligible disparity (rays nearly parallel) is dropped, the point is triangulated with the
/// extrinsics, its depth must be positive and inside a range, and its reprojection error at most
/// a bound in both views.

#include <Eigen/Core>

#include "dlvins/camera/camera_model.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::frontend {

/// Keys `stereo.*`.
struct StereoGateOptions {
  /// Rays closer than this (angle x the virtual focal) are not triangulated [px].
  double min_disparity_px = 0.5;
  double min_depth_m = 0.1;           ///< nearest depth in cam0 kept [m]
  double max_depth_m = 60.0;          ///< farthest depth in cam0 kept [m]
  double max_reprojection_px = 1.5;   ///< in both views [px of each camera]
};
void describeOptions(config::OptionScope& scope, StereoGateOptions& options);

enum class StereoVerdict { Kept, NoDisparity, Depth, Reprojection };

class StereoGate {
 public:
  /// cam0 and cam1 of a rig (T_B_C of each gives the extrinsics).
  StereoGate(const camera::CameraCalibration& cam0, const camera::CameraCalibration& cam1,
             const StereoGateOptions& options);
  /// `px0` in cam0, `px1` in cam1 (distorted pixels).
  StereoVerdict check(const Eigen::Vector2d& px0, const Eigen::Vector2d& px1) const;

 private:
  // (filled in by the implementation)
};

}  // namespace dlvins::frontend
