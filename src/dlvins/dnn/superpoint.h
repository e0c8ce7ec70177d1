#pragma once
/// \file
/// SuperPoint v1 (DeTone, Malisiewicz, Rabinovich, CVPRW 2018) in LibTorch: the network of
/// MagicLeap's SuperPointPretrainedNetwork and its post-processing. Internal to dnn/ (includes torch).
///
/// Checkpoint layout: MagicLeap's `superpoint_v1.pth` state dict (`conv1a.weight`, `conv1a.bias`, ...,
/// `convPa/convPb` detector head with 65 channels, `convDa/convDb` descriptor head with 256),
/// 1,300,865 parameters. cvg/LightGlue's `superpoint_v1.pth` uses the same names, so both load.
///
/// Post-processing defaults (both official codes were read; where they differ we say which we follow):
///  - dense scores: softmax over the 65 channels, dustbin dropped, depth-to-space to full resolution
///    (channel c of cell (i, j) is pixel (8i + c/8, 8j + c%8)) - identical in both codes. We use a
///    numerically stable softmax (MagicLeap divides exp() by sum + 1e-5; the difference is < 1e-5).
///  - confidence threshold 0.015, kept when score >= threshold: MagicLeap's demo (`conf_thresh`).
///    LightGlue uses `detection_threshold` 0.0005 (strictly greater); set the option to follow it.
///  - NMS radius 4 in the infinity norm: the exact greedy NMS of MagicLeap's `nms_fast` (best first,
///    each kept point suppresses the (2r+1)^2 box around it). LightGlue's `simple_nms` is a max-pool
///    approximation of the same (radius 4); it can differ on chains of nearby peaks.
///  - border removal 4 px, applied after NMS (so border points still suppress): both codes.
///  - top-k by score after border removal (LightGlue's `max_num_keypoints`; MagicLeap has no cap).
///  - descriptors: the coarse map is L2-normalised per cell, bilinearly sampled at the keypoints and
///    normalised again. Coordinates follow LightGlue's `sample_descriptors` (the sampler LightGlue
///    matches were trained with): x' = (x - (s/2 - 0.5)) / (Wc*s - s/2 - 0.5) * 2 - 1 with
///    align_corners = true, s = 8 (MagicLeap's demo uses x / (W/2) - 1, written for the pre-1.3
///    grid_sample; it differs by < 0.5 cell).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <torch/types.h>

#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/onednn_convnet.h"

namespace dlvins::dnn {

/// Post-processing parameters of SuperPoint (defaults: MagicLeap's demo, see the file comment).
struct SuperPointOptions {
  float detection_threshold = 0.015f;  ///< minimum heatmap score, kept when >= [0, 1]
  int nms_radius = 4;                  ///< NMS box half-size (infinity norm) [px], 0 = no NMS
  int remove_borders = 4;              ///< keypoints closer than this to the tensor edge are dropped [px]
  /// Run the convolutions in bfloat16 through oneDNN (fp32 accumulation): about 2x faster on CPUs with
  /// AVX-512 BF16; logits differ from fp32 by ~1e-2. Ignored (fp32) where unsupported, see usesBfloat16().
  bool bfloat16 = false;
  /// fp32 on CPU with oneDNN built in (libdnnl-dev): 3x3 layers of 64+ channels use oneDNN's Winograd
  /// F(4x4, 3x3) where this CPU has it (about 1.6x faster; logits differ from direct convolution by
  /// ~1e-5 relative). false = direct convolution (still with ReLU fused, through oneDNN).
  bool winograd = true;
};

/// Keypoints of one image, best first. Coordinates are in the pixel frame of the input tensor,
/// (0, 0) = centre of the top-left pixel.
struct SuperPointFeatures {
  torch::Tensor keypoints;    ///< [N, 2] float (x, y)
  torch::Tensor scores;       ///< [N] float in [0, 1], descending
  torch::Tensor descriptors;  ///< [N, 256] float, rows L2-normalised; [N, 0] when not requested
};

/// The raw network outputs.
struct SuperPointRaw {
  torch::Tensor logits;       ///< [B, 65, H/8, W/8] detector logits (channel 64 = dustbin)
  torch::Tensor descriptors;  ///< [B, 256, H/8, W/8] unnormalised coarse descriptors; undefined when skipped
};

/// The SuperPoint v1 network with its weights; `forward` runs network and post-processing.
/// Not thread-safe (one instance per thread); CPU unless `device` says otherwise (the post-processing
/// always runs on the CPU and returns CPU tensors). Outputs are made under c10::InferenceMode (read
/// them, or clone() before modifying them in place outside it). Intra-op threads are the caller's
/// (torch::set_num_threads). On CPU the convolutions run through oneDNN with weights reordered once.
class SuperPoint {
 public:
  /// Published parameter count of SuperPoint v1.
  static constexpr int64_t kParameterCount = 1300865;
  static constexpr int64_t kCell = 8;
  static constexpr int64_t kDescriptorDim = 256;

  /// Takes every tensor of the official layout from `weights` (InputError naming `checkpoint` and the
  /// key when one is missing or has another shape). Extra keys are ignored.
  SuperPoint(const StateDict& weights, const std::filesystem::path& checkpoint, SuperPointOptions options = {},
             torch::Device device = torch::kCPU);

  /// `images`: float [B, 1, H, W], values in [0, 1], H and W multiples of 8 (InputError otherwise).
  /// At most `max_keypoints` per image (<= 0: no cap). `masks` is empty or holds one tensor per image,
  /// undefined or [H, W] (nonzero = keypoints allowed); masked pixels neither give nor suppress
  /// keypoints. `descriptors = false` skips the descriptor head.
  std::vector<SuperPointFeatures> forward(const torch::Tensor& images, int max_keypoints, bool descriptors = true,
                                          const std::vector<torch::Tensor>& masks = {});

  /// The network alone (no post-processing); checks `images` as `forward` does.
  SuperPointRaw forwardRaw(const torch::Tensor& images, bool descriptors = true);

  int64_t parameterCount() const;
  const SuperPointOptions& options() const { return options_; }
  /// Whether the bfloat16 path is active (requested, CPU, oneDNN, AVX-512 BF16).
  bool usesBfloat16() const { return bf16_; }
  /// The convolution implementation of layer `i` (0 = conv1a .. 11 = convDb) at the last forward:
  /// oneDNN's name (e.g. "jit_wino_4x3:avx512_core") on the direct oneDNN path, else "libtorch".
  std::string implementation(int layer) const;

 private:
  struct Conv {
    torch::Tensor weight, bias;  // dense [out, in, k, k] / [out]
    torch::Tensor packed;        // the weight reordered for oneDNN (CPU with MKL-DNN), else undefined
    torch::Tensor packed_bias;   // the bias in the oneDNN path's type
    int64_t padding = 0;
  };
  torch::Tensor conv(const Conv& c, const torch::Tensor& x, bool relu) const;

  SuperPointOptions options_;
  torch::Device device_;
  bool mkldnn_ = false;
  bool bf16_ = false;
  std::vector<Conv> convs_;             // conv1a .. conv4b, convPa, convPb, convDa, convDb
  std::unique_ptr<OneDnnConvNet> net_;  // the fp32 CPU path through oneDNN's API (when built in)
  std::vector<uint8_t> suppressed_;     // NMS scratch, reused across frames
};

/// Dense keypoint scores from detector logits [B, 65, Hc, Wc]: softmax over channels, dustbin dropped,
/// depth-to-space. Returns [B, 8 Hc, 8 Wc].
torch::Tensor superPointHeatmap(const torch::Tensor& logits);

/// Keypoints of one heatmap [H, W] (float, CPU): threshold, exact greedy NMS, border removal, top-k
/// (`max_keypoints` <= 0: all), best first; ties are broken by raster order. `mask` as in `forward`.
/// `scratch` is a reusable buffer (resized as needed).
SuperPointFeatures selectSuperPointKeypoints(const torch::Tensor& heatmap, const SuperPointOptions& options,
                                             int max_keypoints, const torch::Tensor& mask = {},
                                             std::vector<uint8_t>* scratch = nullptr);

/// Descriptors [N, C] at `keypoints` [N, 2] (x, y in full-resolution pixels) from one coarse map
/// [C, Hc, Wc] with cells of `cell` pixels: per-cell L2 normalisation, bilinear sampling with
/// LightGlue's coordinate normalisation (see the file comment), zero padding, L2 normalisation.
torch::Tensor sampleSuperPointDescriptors(const torch::Tensor& coarse, const torch::Tensor& keypoints,
                                          int64_t cell = SuperPoint::kCell);

}  // namespace dlvins::dnn
