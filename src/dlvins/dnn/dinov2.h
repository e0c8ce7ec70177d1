#pragma once
/// \file
/// DINOv2 ViT (Oquab et al. 2023) in LibTorch, following facebookresearch/dinov2's
/// DinoVisionTransformer as the released backbones are built (hub/backbones.py: patch 14,
/// positional embedding for 518 x 518 = 37 x 37 patches, layer scale, MLP feed-forward, no
/// chunking). Loads the official checkpoints (`dinov2_vits14_pretrain.pth`, also ViT-B/L with the
/// MLP feed-forward, and the `_reg` variants with register tokens) as they are. Torch-free header.
///
/// Output: AnyLoc's dense features (Keetha et al. 2023): the patch rows of one facet of one block.
/// AnyLoc reads the value facet of layer 31 for ViT-G/14; for ViT-S/14 its ablation
/// (paper_utils/data/ablations/vit_and_layer/dinov2_vit_*.csv in AnyLoc/AnyLoc) reports layer 10
/// value (of 12 blocks, 0-based as AnyLoc's `blocks[layer].attn.qkv` hook) as the ViT-S setting on
/// Baidu, Oxford and Pitts30k: that is the default here. Value features are L2-normalized per
/// patch as AnyLoc's extractor does (norm_descs).
///
/// Input: an 8-bit grey image replicated to RGB, scaled to [0, 1], resized (antialiased bicubic,
/// aspect ratio kept) to `input_width`, centre-cropped to a multiple of 14 rows (AnyLoc resizes,
/// then CenterCrop to multiples of 14), normalized with ImageNet's mean / std.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dlvins/core/image.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::dnn {

struct Dinov2Options {
  // Out of line: GCC 12 at -O3 reports copies of RunOptions (which holds this), inlined, as
  // reading `facet` uninitialized (-Wmaybe-uninitialized, a known false positive).
  Dinov2Options();
  Dinov2Options(const Dinov2Options&);
  Dinov2Options(Dinov2Options&&) noexcept;
  Dinov2Options& operator=(const Dinov2Options&);
  Dinov2Options& operator=(Dinov2Options&&) noexcept;
  ~Dinov2Options();

  /// Network input width [px], a multiple of 14; the height follows the image's aspect ratio
  /// (floor), centre-cropped to a multiple of 14. 0 = the image's own size, both sides cropped.
  /// 224 on a 752 x 480 EuRoC image: 16 x 10 patches, 35 ms for ViT-S/14 on one core here
  /// (anyloc_bench); 336: 24 x 15 patches, 85 ms; 448: 32 x 20, 175 ms.
  int input_width = 224;
  /// Block (0-based) whose facet is read; AnyLoc's ViT-S/14 choice is 10 (of 0..11).
  int layer = 10;
  /// query | key | value (blocks[layer].attn.qkv's output, split in three) | token (the block's
  /// output, before the final norm).
  std::string facet = "value";
  /// Attention heads; 0 = width / 64 (every released DINOv2 ViT has 64-d heads: ViT-S 6).
  int heads = 0;
  /// LibTorch intra-op threads for a forward pass, 0 = LibTorch's default. 1 by default: the
  /// loop closer shares the cores with the odometry, and at 224 px a second thread gains little
  /// (anyloc_bench: 35 ms on 1 thread, ~40 ms on 2 of this 2-core machine, up to 10x worse when the
  /// other core is busy: OpenMP threads wait for each other).
  int threads = 1;
  /// L2-normalize each patch feature (AnyLoc's extractor does, norm_descs).
  bool normalize = true;
};
void describeOptions(config::OptionScope& scope, Dinov2Options& options);

/// The architecture a checkpoint holds.
struct Dinov2Config {
  int width = 384;        ///< embedding size d
  int depth = 12;         ///< blocks
  int heads = 6;          ///< attention heads
  int mlp_hidden = 1536;  ///< fc1 outputs
  int patch = 14;         ///< patch size [px]
  int pos_grid = 37;      ///< pos_embed holds pos_grid^2 patch positions (+ 1 for the class token)
  int registers = 0;      ///< register tokens (the *_reg checkpoints: 4)
  bool layer_scale = true;
};

/// The official key names and shapes of `config` (for the model catalog and tests).
std::vector<std::pair<std::string, std::vector<std::int64_t>>> dinov2ParameterShapes(const Dinov2Config& config);

class Dinov2 {
 public:
  /// Loads a checkpoint with the official key names (see dinov2ParameterShapes). Width, depth,
  /// MLP size, patch size, positional grid and registers come from the tensors, heads from
  /// `options.heads` (0: width / 64). InputError naming the file and the key for a missing tensor
  /// or one of another shape; naming the option ("layer", "facet", "heads", "input_width") when
  /// it does not fit the file.
  static std::unique_ptr<Dinov2> load(const std::filesystem::path& file, const Dinov2Options& options);
  /// A checkpoint given as a file (exists, or has a .pth / .pt extension) or a catalog model
  /// name ("" = dinov2_vits14), looked up with requireModelFile; `option` names the option in the
  /// not-found message (e.g. "loop.dinov2").
  static std::filesystem::path resolveCheckpoint(const std::string& checkpoint, const std::string& models_dir,
                                                 const std::string& option);
  ~Dinov2();
  Dinov2(const Dinov2&) = delete;
  Dinov2& operator=(const Dinov2&) = delete;

  const Dinov2Config& config() const;
  const Dinov2Options& options() const;
  const std::filesystem::path& file() const;
  /// Size of one patch feature (the width; 384 for ViT-S).
  int featureDim() const { return config().width; }

  /// The network input size for an image of `width` x `height` [px] (see Dinov2Options).
  /// InputError (field "input_width") when fewer than one patch row or column remains.
  std::pair<int, int> inputSize(int width, int height) const;

  /// Dense features of a grey (1-channel) image: `out` = rows * cols rows of featureDim() floats,
  /// patch grid row-major (the buffer is reused). Not thread-safe (one workspace per network).
  void patchFeatures(const Image8U& image, std::vector<float>& out, int& rows, int& cols);

  /// What one forward pass of an already normalized input gives (any pointer may be null; the
  /// pass stops after `layer` when only the facet is asked for).
  struct Outputs {
    std::vector<float>* facet = nullptr;       ///< [rows*cols, width] the facet, not normalized
    std::vector<float>* final_norm = nullptr;  ///< [rows*cols, width] x_norm_patchtokens
    std::vector<float>* pos_embed = nullptr;   ///< [1 + rows*cols, width] the interpolated embedding
  };
  /// `image` is [3, height, width] row-major, normalized; height and width multiples of the patch.
  void forward(const float* image, int height, int width, const Outputs& outputs);

 private:
  Dinov2();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dlvins::dnn
