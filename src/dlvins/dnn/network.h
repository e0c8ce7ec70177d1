#pragma once
/// \file
/// What a keypoint network implements to plug into the shared machinery (pre-processing, device,
/// threads, warm-up, mask / cap handling, stereo batches: `LearnedExtractor` in
/// learned_extractor.h). Internal to dnn/ (includes torch).
///
/// A network author writes one class deriving from `KeypointNetwork` (weights from a `StateDict`,
/// forward pass, keypoint selection as in the official code), one `ModelInfo` entry in
/// model_catalog.cpp, and one factory line in learned_extractors.cpp.

#include <string>
#include <vector>

#include <torch/types.h>

#include "dlvins/dnn/preprocess.h"

namespace dlvins::dnn {

/// Candidates of one image, best first, in the network input's pixels ((0,0) = centre of its
/// top-left pixel).
struct Detections {
  torch::Tensor keypoints;    ///< [N, 2] float32 (x, y)
  torch::Tensor scores;       ///< [N] float32 in [0, 1], descending
  torch::Tensor covariances;  ///< [N, 2, 2] float32, or undefined when the model predicts none
};

class KeypointNetwork {
 public:
  virtual ~KeypointNetwork() = default;
  virtual std::string name() const = 0;
  /// Input channels, grid and the official repository's pre-processing for this model.
  virtual PreprocessSpec preprocessing() const = 0;
  /// Descriptor length (0 = none).
  virtual int descriptorDim() const = 0;
  /// Moves the weights; called once by the adapter before the warm-up.
  virtual void to(const torch::Device& device) = 0;
  /// Forward pass over `batch` ([B, C, H, W] float32 in [0, 1], C and H, W as `preprocessing()`
  /// asks). All candidates of each image (the adapter filters by mask / padding and caps).
  /// `with_descriptors` false allows the network to skip its descriptor head.
  virtual std::vector<Detections> detect(const torch::Tensor& batch, bool with_descriptors) = 0;
  /// [N, D] L2-normalised descriptors of image `b` of the last `detect` at `keypoints` ([N, 2]
  /// network-input pixels). Only called after `detect(..., true)`.
  virtual torch::Tensor describe(int b, const torch::Tensor& keypoints) = 0;
};

}  // namespace dlvins::dnn
