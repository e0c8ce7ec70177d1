#pragma once
/// \file
/// The landmarks of the sliding window: per track id, where it starts in the window and its
/// observations per frame (cam0, and cam1 when stereo matched), its inverse depth in the anchor
/// (first observing) cam0 frame, keyframe decisions by parallax, triangulation and window shifts.

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/se3.h"
#include "dlvins/estimator/factors/projection_factor.h"
#include "dlvins/frontend/feature_frame.h"

namespace dlvins::estimator {

struct FeatureObservation {
  PlaneObservation cam0;
  bool stereo = false;    ///< whether cam1 holds a stereo match
  PlaneObservation cam1;  ///< valid when `stereo`
};

struct Landmark {
  std::uint64_t id = 0;
  int start_frame = 0;                        ///< window index of the first observation
  std::vector<FeatureObservation> observations;  ///< one per frame from start_frame on
  double inverse_depth = -1.0;                ///< in the anchor cam0; <= 0 = not triangulated
  int endFrame() const { return start_frame + static_cast<int>(observations.size()) - 1; }
};

struct FeatureManagerOptions {
  double min_parallax_px = 10.0;   ///< average parallax that makes a new keyframe [px on the virtual focal, kVirtualFocalPx]
  int min_tracked_for_keyframe = 20;  ///< fewer continued tracks also make a keyframe
  double min_depth_m = 0.1;        ///< triangulations nearer than this are rejected [m]
  double max_depth_m = 100.0;
};

class FeatureManager {
 public:
  explicit FeatureManager(const FeatureManagerOptions& options = {}) : options_(options) {}

  /// Adds the features of window frame `frame_index` (the newest). Returns whether the frame
  /// before it should stay a keyframe (true: marginalize the oldest; false: drop the
  /// second-newest), from the average parallax of tracks seen in the two frames before.
  /// `covariances[c][k]`: the normalized-plane covariance of keypoint k of camera c
  /// (normalizedCovariances()); kept with the observation, empty where absent.
  bool addFrame(int frame_index, const frontend::FeatureFrame& features, double td,
                const std::vector<std::vector<std::optional<Eigen::Matrix2d>>>& covariances = {});

  /// Triangulates every landmark without depth: stereo in its first frame when available, else
  /// from all its observations (DLT). `T_W_C0[k]` is cam0's pose in window frame k.
  void triangulate(const std::vector<SE3>& T_W_C0, const SE3& T_C0_C1);

  /// Window shifts. Dropping the oldest frame moves depth anchors to the next observation
  /// (`T_W_C0_old`, `T_W_C0_new`: cam0 poses of the old and the next frame).
  void removeOldest(const SE3& T_W_C0_old, const SE3& T_W_C0_new);
  void removeOldestWithoutDepth();  ///< before initialization (no poses yet)
  void removeSecondNewest(int newest_index);
  /// Drops landmarks whose ids are listed (outliers found by the estimator).
  void remove(const std::vector<std::uint64_t>& ids);

  std::map<std::uint64_t, Landmark>& landmarks() { return landmarks_; }
  const std::map<std::uint64_t, Landmark>& landmarks() const { return landmarks_; }
  /// Landmarks observed in at least `min_observations` frames.
  std::size_t usableCount(int min_observations = 2) const;
  /// Average parallax of the last addFrame [px] (for logs).
  double lastParallaxPx() const { return last_parallax_px_; }

 private:
  void dropOldestFrame(const SE3* T_W_C0_old, const SE3* T_W_C0_new);

  FeatureManagerOptions options_;
  std::map<std::uint64_t, Landmark> landmarks_;
  double last_parallax_px_ = 0.0;
};

/// Linear (DLT) triangulation of one point from unit-plane observations and camera poses T_W_C;
/// returns the point in W, or nullopt when it is behind a camera or badly conditioned.
std::optional<Eigen::Vector3d> triangulateDlt(const std::vector<SE3>& T_W_C, const std::vector<Eigen::Vector3d>& points);

}  // namespace dlvins::estimator
