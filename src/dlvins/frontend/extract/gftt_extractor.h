#pragma once
/// \file
/// Shi-Tomasi "good features to track" corners (OpenCV), scores normalized to [0, 1].

#include "dlvins/frontend/extractor.h"

namespace dlvins::frontend {

class GfttExtractor final : public Extractor {
 public:
  explicit GfttExtractor(const ExtractorOptions& options) : options_(options) {}
  std::string name() const override { return "gftt"; }
  Keypoints extract(const Image8U& image, int max_keypoints, const Mask* mask) override;

 private:
  ExtractorOptions options_;
};

}  // namespace dlvins::frontend
