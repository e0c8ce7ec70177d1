#pragma once
/// \file
/// The tracker abstraction: synchronized images in, a FeatureFrame with persistent track ids out.
/// A tracker owns an extractor (new tracks) and optionally a verifier (outlier pairs), and keeps
/// its tracks in a TrackBook (ids, lengths, velocities, bearings, the re-detection policy).
/// Trackers are chosen by name (built-in: lk, lg, nn); a front-end is an extractor plus a tracker, named
/// `<extractor>_<tracker>` (`--frontend gftt_lk` = extractor gftt + tracker lk).

#include <memory>
#include <string>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/image.h"
#include "dlvins/core/registry.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/frontend/feature_frame.h"
#include "dlvins/frontend/matcher.h"
#include "dlvins/frontend/track_book.h"
#include "dlvins/frontend/verifier.h"
#include "dlvins/frontend/verify/stereo_gate.h"

namespace dlvins::frontend {

/// Options of the LK tracker (keys `tracker.*`, beside the track book's).
struct LkOptions {
  int window_px = 21;            ///< LK window side [px]
  int pyramid_levels = 3;        ///< LK pyramid levels above the base
  double fb_threshold_px = 0.5;  ///< forward-backward disagreement that rejects a track [px]
  /// cam1 search starts where a point at this depth would appear (through both calibrations) [m].
  double stereo_depth_guess_m = 5.0;
  /// Stereo matches farther than this from their epipolar line are dropped [px on the virtual
  /// focal plane]; 0 = no gate.
  double stereo_epipolar_px = 2.0;
};
void describeOptions(config::OptionScope& scope, LkOptions& options);

/// Everything a front-end is configured with; each tracker takes what it needs.
struct FrontendOptions {
  ExtractorOptions extractor;
  TrackerOptions tracker;
  LkOptions lk;
  VerifierOptions verifier;
  MatcherOptions matcher;    ///< matching trackers (lg, nn)
  StereoGateOptions stereo;  ///< matching trackers: the cam0-cam1 gate
};

class Tracker {
 public:
  virtual ~Tracker() = default;
  virtual std::string name() const = 0;
  /// One synchronized frame; images[c] is camera c (size must match its calibration). Fewer
  /// images than cameras is allowed (mono on a stereo rig).
  virtual FeatureFrame track(Timestamp t_ns, std::uint64_t seq, const std::vector<const Image8U*>& images) = 0;
};

/// What a tracker factory receives.
struct TrackerParts {
  std::vector<camera::CameraCalibration> cameras;
  std::string extractor_name;  ///< the extractor's registry name (a matcher picks its weights by it)
  std::unique_ptr<Extractor> extractor;
  std::unique_ptr<Verifier> verifier;  ///< null: no verification
  FrontendOptions options;
};

using TrackerFactory = std::function<std::unique_ptr<Tracker>(TrackerParts)>;
/// Trackers by name; built-in: lk, lg (LightGlue matching), nn (mutual nearest neighbour).
Registry<TrackerFactory>& trackerRegistry();

/// A front-end composed from names: extractor `extractor`, tracker `tracker`, verifier
/// `options.verifier.name`; InputError naming the unknown one.
std::unique_ptr<Tracker> makeFrontend(const std::string& extractor, const std::string& tracker,
                                      std::vector<camera::CameraCalibration> cameras, const FrontendOptions& options);

/// Splits "<extractor>_<tracker>" at its last '_' ("gftt_lk" -> gftt, lk); InputError naming
/// `--frontend` when either part is not registered.
std::pair<std::string, std::string> splitFrontendName(const std::string& frontend);

}  // namespace dlvins::frontend
