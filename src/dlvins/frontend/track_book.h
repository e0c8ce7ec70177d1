#pragma once
/// \file
/// The tracks of a front-end, kept the same way for every tracker: persistent ids, track lengths,
/// scores, the spacing and re-detection policy (longest tracks first, new keypoints only away from
/// live ones, up to the cap), and the per-camera FeatureFrame with bearings, normalized
/// coordinates and their velocities. A tracker only moves the tracks (LK, matching, ...).

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/timestamp.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/frontend/feature_frame.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::frontend {

/// Options every tracker shares (keys `tracker.*`).
struct TrackerOptions {
  int max_features = 256;         ///< keypoint cap per frame (cam0)
  double min_distance_px = 30.0;  ///< new keypoints keep this far from live tracks [px]
  int border_px = 1;              ///< tracks closer than this to the image edge are dropped [px]
  int min_tracks = 15;            ///< fewer cam0 tracks than this is reported as a failure
  bool stereo = true;             ///< track into cam1 when there is one
  /// Matching trackers (lg, nn): keypoints detected per frame and camera to match against, 0 =
  /// max_features. More candidates than the cap keep tracks alive where the detector's best
  /// max_features change from frame to frame; the tracks stay capped at max_features.
  int match_candidates = 0;
};
void describeOptions(config::OptionScope& scope, TrackerOptions& options);

class TrackBook {
 public:
  struct Track {
    std::uint64_t id = 0;
    Eigen::Vector2f px;  ///< in cam0 [px]
    int length = 1;      ///< frames tracked in cam0
    float score = 0.0f;
    /// The descriptor of its latest detection (matching trackers; empty for LK).
    Eigen::VectorXf descriptor;
    float scale = 0.0f, orientation = 0.0f;  ///< SIFT: of its latest detection
    /// The pixel covariance of this frame's observation when the extractor predicts one and the
    /// observation is that detection (a matched or new one; not an optical-flow track).
    std::optional<Eigen::Matrix2f> covariance;
  };

  TrackBook(std::vector<camera::CameraCalibration> cameras, const TrackerOptions& options);

  /// InputError unless there are 1..cameras images, each grey and of its camera's size.
  void checkImages(const std::vector<const Image8U*>& images) const;
  /// Whether a previous frame exists (tracks to continue).
  bool hasPrevious() const { return has_previous_; }
  std::vector<Track>& tracks() { return tracks_; }
  const std::vector<Track>& tracks() const { return tracks_; }
  /// Inside the image by at least border_px (camera 0's size).
  bool inside(const Eigen::Vector2f& px, int width, int height) const;

  /// Orders the tracks longest first, drops those within min_distance_px of a longer one, and
  /// returns the mask where new keypoints may go (image size of cam0).
  const Mask& spaceTracks(int width, int height);
  /// Keypoints still wanted to reach the cap.
  int wanted() const { return options_.max_features - static_cast<int>(tracks_.size()); }
  /// New tracks from detections (best first), skipping those too near the border; with
  /// `allowed`, only detections k with allowed[k]. Returns how many were added.
  int addDetections(const Keypoints& keypoints, int width, int height, const std::vector<bool>* allowed = nullptr);

  /// Starts the output of a frame with `cameras` cameras.
  FeatureFrame beginFrame(Timestamp t_ns, std::uint64_t seq, std::size_t cameras) const;
  /// Adds every track to camera 0 of `frame` and drops the ones whose pixel does not unproject.
  void addCam0(FeatureFrame& frame);
  /// Adds track `k` as seen at `px` in camera `c` (a stereo partner); false when `px` does not
  /// unproject in front of the camera.
  /// `covariance`: the observation's pixel covariance (cam0: the track's own). A frame with any
  /// covariance carries one per observation (NaN where unknown: weighted isotropically).
  bool addObservation(FeatureFrame& frame, std::size_t c, const Track& track, const Eigen::Vector2f& px,
                      const std::optional<Eigen::Matrix2f>& covariance = std::nullopt) const;
  /// Sets the failure when too few tracks remain and remembers the frame (velocities, stamp).
  void endFrame(FeatureFrame& frame);

  const camera::CameraModel& camera(std::size_t c) const { return *cameras_[c].model; }
  const std::vector<camera::CameraCalibration>& cameras() const { return cameras_; }
  const TrackerOptions& options() const { return options_; }

 private:
  std::vector<camera::CameraCalibration> cameras_;
  TrackerOptions options_;
  std::vector<Track> tracks_;
  std::uint64_t next_id_ = 0;
  bool has_previous_ = false;
  Timestamp t_prev_ = 0;
  Mask mask_;
  /// Normalized coordinates of each id in the previous frame, per camera, for velocities.
  std::vector<std::map<std::uint64_t, Eigen::Vector2d>> prev_normalized_;
};

}  // namespace dlvins::frontend
