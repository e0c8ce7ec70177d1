#pragma once
/// \file
/// ALIKED (Zhao et al., "ALIKED: A Lighter Keypoint and Descriptor Extraction Network via
/// Deformable Transformation", 2023) in LibTorch: the dense encoder (ConvBlock, ResBlocks, DCN in
/// blocks 3 and 4), the multi-scale aggregation, the score head, DKD keypoint selection with
/// soft-argmax refinement and the SDDH descriptor head, reading the official state_dict key names.
/// Internal to dnn/ (includes torch).
///
/// Speed: the 4 * dim/4-channel full-resolution feature map of the official code is never
/// materialised. The score head's first 1x1 conv is linear, so it is applied per scale before the
/// (linear) upsampling; SDDH reads normalised features only at the pixels it needs, computed from
/// the per-scale maps. `denseFeatureMap` is the literal official computation (tests compare).
/// On CPU every convolution (1x1 included) goes to oneDNN through at::mkldnn_convolution on
/// channels-last tensors (at::conv2d sends 1x1 convs on one thread, and at::addmm sends the
/// deformable conv's product, to the slow generic BLAS); the full-resolution score head's
/// upsample-and-add, its 8/4/4-channel 3x3 convs, SELU and the NMS run as our own vector loops
/// (AVX-512/AVX2 clones), equal to the ATen/oneDNN ops up to float rounding (`denseScoreMap`
/// keeps the ATen/oneDNN path; tests compare). `encode`/`detect` take optional StageTimes for
/// profiling (bench/aliked_bench with DLVINS_PROFILE=1).

#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <torch/types.h>

#include "dlvins/dnn/aliked_ops.h"
#include "dlvins/dnn/checkpoint.h"

namespace dlvins::dnn {

/// The official ALIKED_CFGS entries.
struct AlikedConfig {
  std::string name;
  int64_t c1, c2, c3, c4, dim, K, M;
};
/// "aliked-t16", "aliked-n16", "aliked-n16rot", "aliked-n32"; InputError (field "model") otherwise.
const AlikedConfig& alikedConfig(const std::string& name);
std::vector<std::string> alikedModelNames();

/// A checkpoint tensor the network reads: key (without prefix) and shape.
struct TensorSpec {
  std::string key;
  std::vector<int64_t> shape;
};
/// Every tensor ALIKED reads (BatchNorm's num_batches_tracked, which it does not need, excluded).
std::vector<TensorSpec> alikedTensorSpecs(const AlikedConfig& cfg);

/// DKD (official soft_detect.py) parameters, with the official ALIKED defaults.
struct DkdOptions {
  int radius = 2;            ///< NMS / soft-argmax window (2r+1)^2; also the removed border
  int top_k = -1;            ///< > 0: the top_k strongest NMS maxima; <= 0: threshold mode
  float scores_th = 0.2f;    ///< threshold mode: maxima above it (if none: above the map's mean)
  int n_limit = 5000;        ///< threshold mode: at most this many (the strongest)
  float temperature = 0.1f;  ///< soft-argmax temperature (official "tuned temperature")
};

/// Everything a forward pass needs beyond the batch.
struct AlikedRunOptions {
  DkdOptions dkd;
  bool descriptors = true;           ///< false skips SDDH
  std::vector<ImageRegion> regions;  ///< per image (empty = whole tensors)
  torch::Tensor allowed;             ///< optional [B, H, W] bool: detect only where true
};

/// Per-scale outputs of the encoder for a batch, from which features are read on demand.
struct AlikedDense {
  torch::Tensor score;  ///< [B, 1, H, W] sigmoid scores
  torch::Tensor x1;     ///< [B, dim/4, H, W] full-resolution features
  torch::Tensor x2;     ///< [B, dim/4, H/2, W/2]
  torch::Tensor x3;     ///< [B, dim/4, H/8, W/8]
  torch::Tensor x4;     ///< [B, dim/4, H/32, W/32]
  int64_t height = 0, width = 0;
};

class Aliked {
 public:
  /// Builds `model_name` from a state_dict with the official key names (prefix "" or e.g. "model.");
  /// every tensor is checked by name and shape; InputError naming `file` and the key otherwise.
  Aliked(const std::string& model_name, const StateDict& dict, const std::filesystem::path& file,
         const std::string& prefix = {});

  const AlikedConfig& config() const { return cfg_; }
  static constexpr int kGridMultiple = 32;  ///< H and W of the input must be multiples of this
  static constexpr int kInputChannels = 3;
  int64_t descriptorDim() const { return cfg_.dim; }

  /// Keypoints (+ descriptors) of a pre-processed batch [B, 3, H, W] (float, RGB in [0, 1]).
  std::vector<NetFeatures> forward(const torch::Tensor& batch, const AlikedRunOptions& options = {}) const;

  /// Moves the encoder's weights to `device` (CUDA: ATen kernels there). Keypoint selection and
  /// descriptors always run on the CPU: `forward` moves the dense outputs there (`onCpu`).
  void to(const torch::Device& device);
  /// `dense` with its score map (and with `features`, the per-scale maps) on the CPU.
  static AlikedDense onCpu(const AlikedDense& dense, bool features);

  // Stages, public for tests and for RaCo (which describes its own keypoints with them).
  /// The dense outputs, on the batch's device.
  AlikedDense encode(const torch::Tensor& batch, StageTimes* times = nullptr) const;
  /// DKD on image `b` of the score map: keypoints [N, 2] (tensor frame) and scores [N], best first.
  std::pair<torch::Tensor, torch::Tensor> detect(const AlikedDense& dense, int64_t b, const DkdOptions& dkd,
                                                 const ImageRegion& region, const torch::Tensor& allowed,
                                                 StageTimes* times = nullptr) const;
  /// SDDH descriptors [N, dim] of image `b` at `keypoints` [N, 2] (tensor frame).
  torch::Tensor describe(const AlikedDense& dense, int64_t b, const torch::Tensor& keypoints,
                         const ImageRegion& region) const;
  /// SDDH on an explicit [C, h, w] feature map (the official code path; `keypoints` in its frame).
  torch::Tensor describeDense(const torch::Tensor& feature_map, const torch::Tensor& keypoints) const;
  /// Normalised features [P, dim] at integer pixels `xy` [P, 2] (long, tensor frame), zero outside
  /// `region`.
  torch::Tensor pixelFeatures(const AlikedDense& dense, int64_t b, const torch::Tensor& xy,
                              const ImageRegion& region) const;
  /// Bilinear samples [P, dim] of the normalised feature map at positions `xy` [P, 2] (float,
  /// tensor frame), zero outside `region` (what grid_sample reads on the unpadded map): plain
  /// loops over the per-scale maps, the fast path of `describe`.
  torch::Tensor sampleFeatures(const AlikedDense& dense, int64_t b, const torch::Tensor& xy,
                               const ImageRegion& region) const;
  /// The official dense feature map [B, dim, H, W] (L2-normalised concat of the upsampled scales).
  torch::Tensor denseFeatureMap(const AlikedDense& dense) const;
  /// The official score map computed from the dense concatenation (for tests).
  torch::Tensor denseScoreMap(const AlikedDense& dense) const;

 private:
  torch::Tensor scoreHeadTail(torch::Tensor s) const;
  torch::Tensor sddh(const torch::Tensor& patches, const torch::Tensor& kpts_rel,
                     const std::function<torch::Tensor(const torch::Tensor&)>& features_at, double max_offset) const;

  AlikedConfig cfg_;
  ConvUnit b1c1_, b1c2_;
  ConvUnit b2c1_, b2c2_, b2down_;
  DeformUnit b3c1_, b3c2_, b4c1_, b4c2_;
  ConvUnit b3down_, b4down_;
  ConvUnit agg1_, agg2_, agg3_, agg4_;
  torch::Tensor score0_;                ///< [8, dim] first score-head layer
  std::vector<ConvUnit> score0_parts_;  ///< its 4 column blocks as 1x1 convs [8, dim/4, 1, 1]
  ConvUnit score1_, score2_, score3_;
  // SDDH
  torch::Tensor off0_w_;                    ///< [2M, K*K*dim] with columns in (row, col, channel) order
  torch::Tensor off0_b_, off1_w_, off1_b_;  ///< [2M], [2M, 2M], [2M]
  torch::Tensor off0_conv_w_;               ///< original [2M, dim, K, K] (dense path)
  torch::Tensor sf_w_;                      ///< [dim, dim]
  torch::Tensor agg_w_;                     ///< [M*dim, dim]
};

}  // namespace dlvins::dnn
