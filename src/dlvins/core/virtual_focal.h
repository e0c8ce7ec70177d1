#pragma once
/// \file
/// The virtual focal length of the normalized image plane: pixel thresholds that are applied to
/// undistorted bearings (RANSAC, epipolar gates, parallax, reprojection noise) are given in pixels
/// of a pinhole camera with this focal, whatever the real camera (VINS-Fusion's FOCAL_LENGTH).

namespace dlvins {

inline constexpr double kVirtualFocalPx = 460.0;

}  // namespace dlvins
