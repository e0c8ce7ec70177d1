// The front-end's registries and its built-in parts, one line each: extractors (gftt; the
// learned ones come from dnn::registerLearnedExtractors), sift, trackers (lk), verifiers
// (fm_ransac, magsac).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"
#include "dlvins/frontend/extract/gftt_extractor.h"
#include "dlvins/frontend/extract/sift_extractor.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/frontend/track/lk_tracker.h"
#include "dlvins/frontend/track/matching_tracker.h"
#include "dlvins/frontend/tracker.h"
#include "dlvins/frontend/verifier.h"
#include "dlvins/frontend/verify/fm_ransac.h"
#include "dlvins/frontend/verify/magsac.h"

namespace dlvins::frontend {

Registry<ExtractorFactory>& extractorRegistry() {
  static Registry<ExtractorFactory> r("extractor", "--extractor", [](Registry<ExtractorFactory>& reg) {
    reg.add(
        "gftt", [](const ExtractorOptions& o) { return std::make_unique<GfttExtractor>(o); },
        "Shi-Tomasi corners (OpenCV goodFeaturesToTrack), VINS-Fusion's detector");
    reg.add(
        "sift", [](const ExtractorOptions& o) { return std::make_unique<SiftExtractor>(o); },
        "SIFT (OpenCV) with RootSIFT descriptors, scales and orientations as sift_lightglue reads them");
  });
  return r;
}

Registry<TrackerFactory>& trackerRegistry() {
  static Registry<TrackerFactory> r("tracker", "--tracker", [](Registry<TrackerFactory>& reg) {
    reg.add(
        "lk",
        [](TrackerParts p) {
          return std::make_unique<LkTracker>(std::move(p.cameras), std::move(p.extractor), std::move(p.verifier),
                                             p.options.tracker, p.options.lk);
        },
        "pyramidal Lucas-Kanade optical flow, temporal and left-right, forward-backward checked");
    const auto matching = [](const std::string& tracker, const std::string& matcher) {
      return [tracker, matcher](TrackerParts p) -> std::unique_ptr<Tracker> {
        MatcherOptions m = p.options.matcher;
        m.name = matcher;
        auto made = makeMatcher(m, p.extractor_name);
        return std::make_unique<MatchingTracker>(tracker, std::move(p.cameras), std::move(p.extractor),
                                                 std::move(made), std::move(p.verifier), p.options.tracker,
                                                 p.options.stereo);
      };
    };
    reg.add("lg", matching("lg", "lightglue"),
            "LightGlue matching of each frame's detections to the previous frame's tracks and to cam1's");
    reg.add("nn", matching("nn", "nn"),
            "mutual nearest-neighbour + ratio-test matching to the previous frame's tracks and to cam1's");
  });
  return r;
}

Registry<VerifierFactory>& verifierRegistry() {
  static Registry<VerifierFactory> r("verifier", "verifier.name", [](Registry<VerifierFactory>& reg) {
    reg.add(
        "fm_ransac", [](const VerifierOptions& o) { return std::make_unique<FmRansacVerifier>(o); },
        "fundamental-matrix RANSAC on the virtual focal plane (VINS-Fusion's)");
    reg.add(
        "magsac", [](const VerifierOptions& o) { return std::make_unique<MagsacVerifier>(o); },
        "MAGSAC++ essential matrix (OpenCV USAC, fixed seed), then a symmetric epipolar gate");
    reg.add(
        "none", [](const VerifierOptions&) { return std::unique_ptr<Verifier>(); }, "no verification");
  });
  return r;
}

void describeOptions(config::OptionScope& s, ExtractorOptions& o) {
  s.add("min_distance_px", o.min_distance_px, "gftt: minimum spacing of corners [px]").atLeast(0.0);
  s.add("quality_level", o.quality_level, "gftt: corner quality relative to the best corner")
      .greaterThan(0.0)
      .atMost(1.0);
  s.add("block_size", o.block_size, "gftt: structure tensor window [px]").atLeast(1);
  s.add("model", o.model, "learned extractor checkpoint variant, \"\" = the extractor's default");
  s.add("models_dir", o.models_dir, "checkpoints are looked for here first");
  s.add("device", o.device, "cpu or cuda").oneOf({"cpu", "cuda"});
  s.add("threads", o.threads, "LibTorch intra-op threads, 0 = LibTorch's default").atLeast(0);
  s.add("preprocess", o.preprocess, "letterbox (the paper's) or official (each repository's)")
      .oneOf({"letterbox", "official"});
  s.add("descriptors", o.descriptors, "run the descriptor head (LK tracking needs none)");
}

void describeOptions(config::OptionScope& s, VerifierOptions& o) {
  s.add("name", o.name, "verifier of temporal tracks (registry name): fm_ransac | magsac | none");
  s.add("threshold_px", o.threshold_px, "inlier threshold [px on the virtual focal plane]").greaterThan(0.0);
  s.add("confidence", o.confidence, "RANSAC confidence").greaterThan(0.0).atMost(1.0);
  s.add("min_points", o.min_points, "fewer correspondences are kept unverified").atLeast(8);
}

void registerExtractor(const std::string& name, ExtractorFactory factory, std::string description) {
  extractorRegistry().add(name, std::move(factory), std::move(description));
}

std::vector<std::string> extractorNames() { return extractorRegistry().names(); }

std::unique_ptr<Extractor> makeExtractor(const std::string& name, const ExtractorOptions& options) {
  return extractorRegistry().get(name)(options);
}

std::unique_ptr<Verifier> makeVerifier(const VerifierOptions& options) {
  return verifierRegistry().get(options.name)(options);
}

std::unique_ptr<Tracker> makeFrontend(const std::string& extractor, const std::string& tracker,
                                      std::vector<camera::CameraCalibration> cameras, const FrontendOptions& options) {
  const TrackerFactory make_tracker = trackerRegistry().get(tracker);
  TrackerParts parts;
  parts.extractor = makeExtractor(extractor, options.extractor);
  parts.verifier = makeVerifier(options.verifier);
  parts.cameras = std::move(cameras);
  parts.extractor_name = extractor;
  parts.options = options;
  return make_tracker(std::move(parts));
}

std::pair<std::string, std::string> splitFrontendName(const std::string& frontend) {
  const auto known = [] {
    std::vector<std::string> names;
    for (const auto& e : extractorNames())
      for (const auto& t : trackerRegistry().names()) names.push_back(e + "_" + t);
    return fmt::format("{}", fmt::join(names, ", "));
  };
  const auto cut = frontend.rfind('_');
  if (cut == std::string::npos || cut == 0 || cut + 1 == frontend.size())
    throw InputError(
        fmt::format("unknown front-end '{}': expected <extractor>_<tracker> (known: {})", frontend, known()),
        {"", 0, "--frontend"});
  std::pair<std::string, std::string> parts{frontend.substr(0, cut), frontend.substr(cut + 1)};
  if (!extractorRegistry().has(parts.first) || !trackerRegistry().has(parts.second))
    throw InputError(fmt::format("unknown front-end '{}' (known: {})", frontend, known()), {"", 0, "--frontend"});
  return parts;
}

}  // namespace dlvins::frontend
