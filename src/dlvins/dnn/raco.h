#pragma once
/// \file
/// RaCo (Shenoi et al., "RaCo: Ranking and Covariance for Practical Learned Keypoints", 3DV 2026)
/// in LibTorch, after github.com/cvg/RaCo (raco/raco_model.py RacoModel, raco/raco.py RaCo): an
/// ALIKED-n16-shaped encoder with regular convolutions, a score head whose global softmax gives
/// keypoint probabilities, NMS + top-k + soft-argmax refinement, a covariance head predicting a
/// Cholesky factor per pixel (softplus diagonal) and an optional ranker head on the image.
/// Descriptors, as in the official matching demo, come from ALIKED's SDDH (aliked-n16, the
/// LightGlue `ALIKED()` default the demo uses) evaluated at RaCo's keypoints.
/// Internal to dnn/ (includes torch).
///
/// Key names are the official checkpoint's (`model.` + RacoModel's names, as RaCo holds its
/// network in `self.model`). The covariance head runs only on the windows its bilinear lookups
/// need (with the official reflect padding per layer), not on the whole image.

#include <filesystem>
#include <string>
#include <vector>

#include <torch/types.h>

#include "dlvins/dnn/aliked.h"
#include "dlvins/dnn/aliked_ops.h"
#include "dlvins/dnn/checkpoint.h"

namespace dlvins::dnn {

/// Every tensor RaCo reads, with the official names (BatchNorm counters excluded). `ranker`
/// includes the ranker head's.
std::vector<TensorSpec> racoTensorSpecs(bool ranker);

struct RacoRunOptions {
  int max_keypoints = 512;         ///< official default; top-k of the NMS'd probabilities
  int nms_size = 3;                ///< official nms_radius: the (odd) NMS window and refinement patch size
  float subpixel_temp = 0.5f;      ///< official subpixel_temp
  float detection_threshold = -1;  ///< > 0: drop keypoints with a lower probability
  bool covariances = true;
  bool ranker = false;      ///< rank by the ranker head (needs its weights; costly)
  bool descriptors = true;  ///< ALIKED SDDH descriptors (needs the describer)
  std::vector<ImageRegion> regions;
  torch::Tensor allowed;  ///< optional [B, H, W] bool
};

struct RacoFeatures : NetFeatures {
  torch::Tensor ranker_scores;  ///< [N] when ranked
};

class Raco {
 public:
  /// `prefix` is "model." for the official checkpoint. `ranker` = also load the ranker head.
  Raco(const StateDict& dict, const std::filesystem::path& file, bool ranker = false,
       const std::string& prefix = "model.");

  static constexpr int kGridMultiple = 32;
  static constexpr int kInputChannels = 3;
  bool hasRanker() const { return !ranker_.empty(); }

  /// Keypoints, probabilities, covariances (and with `describer`, its descriptors at them) of a
  /// pre-processed batch [B, 3, H, W] (RGB in [0, 1]; the ImageNet normalisation is applied here).
  std::vector<RacoFeatures> forward(const torch::Tensor& batch, const RacoRunOptions& options,
                                    const Aliked* describer = nullptr) const;

  /// Moves the encoder's and the ranker's weights to `device`; selection and the covariance head
  /// run on the CPU (`forward` moves the dense outputs there).
  void to(const torch::Device& device);

  struct Dense {
    torch::Tensor logits;  ///< [B, 1, H, W] raw score map
    torch::Tensor x1;      ///< [B, 32, H, W]
    torch::Tensor x2, x3, x4;
    torch::Tensor image;  ///< normalised input (for the ranker)
  };
  /// On the batch's device.
  Dense encode(const torch::Tensor& batch) const;
  /// Covariances [N, 2, 2] at `keypoints` [N, 2] (tensor frame) of image `b`, via the local windows.
  torch::Tensor covariances(const Dense& dense, int64_t b, const torch::Tensor& keypoints,
                            const ImageRegion& region) const;
  /// The official dense Cholesky maps [B, 3, H, W] (raw head output; for tests).
  torch::Tensor denseCholeskyMaps(const Dense& dense) const;
  /// The ranker map [B, 1, H, W].
  torch::Tensor rankerMap(const Dense& dense) const;

 private:
  struct ResUnit {
    ConvUnit c1, c2, match;
  };
  static torch::Tensor res(const ResUnit& u, const torch::Tensor& x);

  ConvUnit b1c1_, b1c2_;
  ResUnit b2_, b3_, b4_;
  ConvUnit agg1_, agg2_, agg3_, agg4_;
  std::vector<torch::Tensor> score0_parts_;
  ConvUnit score1_, score2_, score3_;
  std::vector<ResUnit> ranker_;
  ConvUnit ranker_out_;
  ConvUnit cov1_, cov2_, cov3_, cov4_;
};

}  // namespace dlvins::dnn
