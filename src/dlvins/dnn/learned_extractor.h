#pragma once
/// \file
/// `LearnedExtractor`: a frontend::Extractor around any `KeypointNetwork`. Internal to dnn/.
///
/// It owns what every network shares: device ("cpu" / "cuda"), intra-op threads, pre-processing
/// ("letterbox" / "official", see preprocess.h), a warm-up forward pass on construction, one batch
/// for several images of the same size (a stereo pair runs as B = 2), the mask (keypoints only
/// where mask == 255), the cap (best `max_keypoints` after masking) and descriptors on / off.

#include <memory>

#include "dlvins/dnn/network.h"
#include "dlvins/frontend/extractor.h"

namespace dlvins::dnn {

class LearnedExtractor final : public frontend::Extractor {
 public:
  /// Warm-up: one forward pass of a `warmup_width` x `warmup_height` zero image (0 = none).
  LearnedExtractor(std::unique_ptr<KeypointNetwork> network, const frontend::ExtractorOptions& options,
                   int warmup_width = 752, int warmup_height = 480);
  ~LearnedExtractor() override;

  std::string name() const override;
  frontend::Keypoints extract(const Image8U& image, int max_keypoints, const frontend::Mask* mask) override;
  std::vector<frontend::Keypoints> extractBatch(const std::vector<const Image8U*>& images, int max_keypoints,
                                                const std::vector<const frontend::Mask*>& masks) override;
  KeypointNetwork& network() { return *network_; }

 private:
  std::unique_ptr<KeypointNetwork> network_;
  frontend::ExtractorOptions options_;
  torch::Device device_;
  bool official_ = false;
};

}  // namespace dlvins::dnn
