#pragma once
/// \file
/// The extractor abstraction: an image maps to at most N keypoints with scores in [0, 1] and
/// optional descriptors / covariances. Implementations are chosen by name through a registry.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/image.h"
#include "dlvins/core/registry.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::frontend {

struct Keypoints {
  std::vector<Eigen::Vector2d> px;  ///< pixel coordinates, (0,0) = centre of the top-left pixel
  std::vector<float> scores;        ///< [0, 1], higher is better
  /// Row k is the L2-normalized descriptor of keypoint k (0 columns when the model has none).
  Eigen::MatrixXf descriptors;
  std::vector<Eigen::Matrix2f> covariances;  ///< empty unless the model predicts them
  /// SIFT: keypoint size, the neighbourhood's diameter = 2 x detection sigma [px] (empty for the others).
  std::vector<float> scales;
  /// SIFT: keypoint angle in [0, 2 pi) from +x towards +y (clockwise as displayed) [rad] (empty for the others).
  std::vector<float> orientations;
  std::size_t size() const { return px.size(); }
};

/// Pixels where new keypoints may be placed: 255 = allowed, 0 = not (row-major, image size).
using Mask = Image8U;

class Extractor {
 public:
  virtual ~Extractor() = default;
  virtual std::string name() const = 0;
  /// At most `max_keypoints` keypoints, best first, only where `mask` allows (when given).
  virtual Keypoints extract(const Image8U& image, int max_keypoints, const Mask* mask) = 0;
  /// Several images at once (a stereo pair runs as one batch of 2 in the networks). `masks` is
  /// empty or holds one entry (possibly null) per image. The default runs `extract` per image.
  virtual std::vector<Keypoints> extractBatch(const std::vector<const Image8U*>& images, int max_keypoints,
                                              const std::vector<const Mask*>& masks) {
    std::vector<Keypoints> out;
    out.reserve(images.size());
    for (std::size_t i = 0; i < images.size(); ++i)
      out.push_back(extract(*images[i], max_keypoints, masks.empty() ? nullptr : masks[i]));
    return out;
  }
};

/// Options every extractor understands; model-specific ones live in the implementation.
struct ExtractorOptions {
  double min_distance_px = 30.0;  ///< minimum spacing of keypoints (GFTT's minDistance) [px]
  double quality_level = 0.01;    ///< GFTT: corner quality relative to the best corner [-]
  int block_size = 3;             ///< GFTT: structure tensor window [px]
  // Learned extractors (implemented in dnn/, the only module that sees LibTorch):
  std::string model;                     ///< checkpoint variant, e.g. "aliked-n16"; "" = the extractor's default
  std::string models_dir;                ///< searched first; then models/ and ../shared/models
  std::string device = "cpu";            ///< "cpu" or "cuda" (InputError when LibTorch has no CUDA)
  int threads = 0;                       ///< intra-op threads, 0 = LibTorch's default
  std::string preprocess = "letterbox";  ///< "letterbox" (the paper's) or "official" (each repository's own)
  bool descriptors = true;               ///< false skips the descriptor head (LK tracking needs none)
};

void describeOptions(config::OptionScope& scope, ExtractorOptions& options);

using ExtractorFactory = std::function<std::unique_ptr<Extractor>(const ExtractorOptions&)>;
/// Extractors by name; built-in: gftt, sift (the learned ones register through dnn::registerLearnedExtractors).
Registry<ExtractorFactory>& extractorRegistry();

/// Makes an extractor by registry name ("gftt", ...); InputError (field "extractor") listing the
/// known names otherwise.
std::unique_ptr<Extractor> makeExtractor(const std::string& name, const ExtractorOptions& options = {});
std::vector<std::string> extractorNames();
/// Registers a factory (one line per implementation, in frontend_registry.cpp or dnn/).
void registerExtractor(const std::string& name, ExtractorFactory factory, std::string description = "");

}  // namespace dlvins::frontend
