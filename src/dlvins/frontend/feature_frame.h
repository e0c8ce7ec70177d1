#pragma once
/// \file
/// What every front-end produces per frame, and all the estimator sees of images: per camera, the
/// tracked features with persistent ids. A feature seen by cam0 and cam1 carries the same id in
/// both (a stereo link). No OpenCV or torch type appears here.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/timestamp.h"

namespace dlvins::frontend {

struct CameraFeatures {
  std::vector<std::uint64_t> ids;
  std::vector<Eigen::Vector2d> keypoints_px;  ///< distorted pixel coordinates, (0,0) = centre of the top-left pixel
  std::vector<Eigen::Vector3d> bearings;      ///< unit bearings in the camera frame (undistorted)
  std::vector<Eigen::Vector2d> normalized;    ///< bearing / bearing.z (z > 0 for tracked features)
  std::vector<Eigen::Vector2d> velocities;    ///< of `normalized` since the previous frame [1/s]
  std::vector<float> scores;                  ///< detector score in [0, 1]
  std::vector<int> track_lengths;             ///< frames this id has been tracked in this camera
  /// Optional per-keypoint 2x2 pixel covariance (learned detectors with a covariance head).
  std::vector<Eigen::Matrix2f> covariances;
  /// Optional: each feature's descriptor from its latest detection (matching trackers, cam0), row
  /// major, descriptor_dim floats per feature (the loop closer verifies with them); empty for LK.
  std::vector<float> descriptors;
  int descriptor_dim = 0;

  std::size_t size() const { return ids.size(); }
};

/// What the front-end did this frame, for feature_tracker.csv (0 where a tracker does not do it).
struct FrontendStats {
  int detected = 0;             ///< cam0 keypoints detected this frame
  int temporal_matches = 0;     ///< cam0 correspondences with the previous frame before verification
  int temporal_rejected = 0;    ///< of those, dropped by the temporal verifier
  int new_tracks = 0;           ///< tracks started this frame
  int stereo_matches = 0;       ///< cam0-cam1 correspondences before the stereo gate
  int stereo_no_disparity = 0;  ///< dropped by the gate: negligible disparity
  int stereo_depth = 0;         ///< dropped by the gate: depth not positive or out of range
  int stereo_reprojection = 0;  ///< dropped by the gate: reprojection error too large
  int stereo_epipolar = 0;      ///< LK: dropped by its epipolar gate (tracker.stereo_epipolar_px)
  double extract_ms = 0.0;      ///< wall time in the extractor this frame [ms] (the rest of the front-end is tracking)
};

struct FeatureFrame {
  Timestamp t_ns = 0;
  std::uint64_t seq = 0;
  std::vector<CameraFeatures> cameras;  ///< cameras[c] belongs to camera c
  /// Empty when tracking went well; otherwise why not (e.g. "too few tracks: 12").
  std::string failure;
  FrontendStats stats;
};

}  // namespace dlvins::frontend
