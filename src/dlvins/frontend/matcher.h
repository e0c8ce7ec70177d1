#pragma once
/// \file
/// The matcher abstraction: the features of two images in, index pairs with scores out. Used by
/// the matching trackers (`*_lg`, `*_nn`) and `dlvins match`. Chosen by name (`matcher.name`):
/// nn (mutual nearest neighbour + Lowe's ratio test, no weights; built in) and lightglue
/// (LightGlue / LighterGlue in LibTorch, registered by dnn::registerLearnedExtractors). No torch
/// or OpenCV type appears here.

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/registry.h"
#include "dlvins/frontend/extractor.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::frontend {

/// The features of one image as a matcher sees them.
struct MatchFeatures {
  std::vector<Eigen::Vector2d> px;  ///< pixel coordinates, (0,0) = centre of the top-left pixel
  /// Row k is the (L2-normalized, or RootSIFT) descriptor of keypoint k.
  Eigen::MatrixXf descriptors;
  std::vector<float> scales;        ///< SIFT only: keypoint size [px] (empty otherwise)
  std::vector<float> orientations;  ///< SIFT only: angle [rad] (empty otherwise)
  int width = 0, height = 0;        ///< the image size (keypoints are normalized by it, as upstream)
  std::size_t size() const { return px.size(); }
};

/// An extractor's keypoints of a `width` x `height` image as a matcher's input.
MatchFeatures toMatchFeatures(const Keypoints& keypoints, int width, int height);

struct Match {
  int i = 0;           ///< row in the first image's features
  int j = 0;           ///< row in the second image's features
  float score = 0.0f;  ///< matcher confidence in [0, 1] (nn: 1 - distance ratio)
};

/// What a matcher reports about its last call (LightGlue's adaptive depth, for benchmarks).
struct MatchStats {
  int layers = 0;  ///< transformer layers run (the deepest pair of the batch); 0 for nn
};

struct MatcherOptions {
  std::string name = "lightglue";  ///< registry name: lightglue | nn
  /// Checkpoint file, or a model name that `dlvins models` lists ("" = the one that fits the
  /// extractor: superpoint -> superpoint_lightglue, xfeat -> xfeat-lighterglue, ...).
  std::string checkpoint;
  std::string models_dir;          ///< searched first for model names; then models/ and ../shared/models
  double filter_threshold = 0.1;   ///< LightGlue: matches scoring below this are dropped [-]
  double depth_confidence = 0.95;  ///< LightGlue early exit (token confidence), -1 = off
  double width_confidence = 0.99;  ///< LightGlue point pruning, -1 = off
  int max_keypoints = 0;           ///< LightGlue: keep at most this many per image (best first), 0 = all
  double ratio = 0.8;              ///< nn: Lowe's ratio (best / second-best distance) below this
  std::string device = "cpu";      ///< "cpu" or "cuda"
  int threads = 0;                 ///< LibTorch intra-op threads, 0 = LibTorch's default
};
void describeOptions(config::OptionScope& scope, MatcherOptions& options);

class Matcher {
 public:
  virtual ~Matcher() = default;
  virtual std::string name() const = 0;
  /// Several pairs at once (a stereo frame's temporal and left-right pairs run as one batch of 2
  /// through LightGlue). Returns one match list per pair: each index at most once per side,
  /// sorted by `i`. A pair with fewer than 2 keypoints on either side gets no matches.
  virtual std::vector<std::vector<Match>> matchBatch(
      const std::vector<std::pair<const MatchFeatures*, const MatchFeatures*>>& pairs) = 0;
  std::vector<Match> match(const MatchFeatures& a, const MatchFeatures& b) { return matchBatch({{&a, &b}}).at(0); }
  virtual MatchStats lastStats() const { return {}; }
};

/// `extractor` is the extractor whose features will be matched ("xfeat", "sift", ...): it picks
/// the default checkpoint and lets the factory reject a checkpoint of another descriptor size.
using MatcherFactory = std::function<std::unique_ptr<Matcher>(const MatcherOptions&, const std::string& extractor)>;
/// Matchers by name; built-in: nn (lightglue registers through dnn::registerLearnedExtractors).
Registry<MatcherFactory>& matcherRegistry();
std::unique_ptr<Matcher> makeMatcher(const MatcherOptions& options, const std::string& extractor);

}  // namespace dlvins::frontend
