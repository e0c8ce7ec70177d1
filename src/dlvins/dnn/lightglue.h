#pragma once
/// \file
/// LightGlue (Lindenberger et al., ICCV 2023) and XFeat's LighterGlue in LibTorch, following
/// cvg/LightGlue's lightglue.py: input projection, learnable Fourier positional encoding applied
/// as rotary embedding in self-attention, per layer a self- and a bidirectional cross-attention
/// block, the log-assignment head (dual softmax + log-sigmoid matchability), token-confidence
/// early exit and point pruning. Internal to dnn/ (includes torch).
///
/// Pairs run as one batch: the 2P images are padded to the longest and masked, early exit is
/// decided per pair (an exited pair leaves the batch), pruning compacts every image's tokens.
/// Results equal running each pair alone (to float rounding).

#include <filesystem>
#include <memory>
#include <vector>

#include <torch/types.h>

#include "dlvins/dnn/checkpoint.h"

namespace dlvins::dnn {

struct LightGlueConfig {
  int input_dim = 256;       ///< descriptor size fed in (input_proj maps it to descriptor_dim)
  int descriptor_dim = 256;  ///< token width d
  int n_layers = 9;
  int num_heads = 4;
  bool add_scale_ori = false;      ///< SIFT: the positional encoding also sees scale and orientation
  double depth_confidence = 0.95;  ///< early exit when this share of tokens is confident, -1 = off
  double width_confidence = 0.99;  ///< prune tokens with matchability below 1 - this, -1 = off
  double filter_threshold = 0.1;   ///< matches scoring below this are dropped [-]
  /// The confidence threshold of layer i: 0.8 + 0.1 exp(-4 i / n_layers), clipped to [0, 1].
  double confidenceThreshold(int layer) const;
};

/// One image of a pair: keypoints already normalized as upstream ((px - size/2) / (max(size)/2)),
/// with scale [px] and orientation [rad] as columns 2 and 3 when add_scale_ori.
struct LightGlueImage {
  torch::Tensor keypoints;    ///< [N, 2] or [N, 4] float32
  torch::Tensor descriptors;  ///< [N, input_dim] float32
};

struct LightGlueResult {
  std::vector<int> i, j;         ///< matched rows of image 0 and image 1 (original indices), sorted by i
  std::vector<float> scores;     ///< exp of the log-assignment entry, in (filter_threshold, 1]
  int layers = 0;                ///< transformer layers run for this pair (upstream's `stop`)
  torch::Tensor log_assignment;  ///< [m'+1, n'+1] over the points kept to the end
  torch::Tensor kept0, kept1;    ///< int64 original indices of the rows / columns of log_assignment
};

/// What one layer left behind, for parity tests (pair 0 of the batch, its kept tokens).
struct LightGlueTrace {
  torch::Tensor encoding0, encoding1;       ///< [N, head_dim/2] Wr(keypoints) (before cos / sin)
  std::vector<torch::Tensor> desc0, desc1;  ///< after each layer run, [kept, d]
};

class LightGlue {
 public:
  /// From a state dict in the released layout (`self_attn.N.*`, `cross_attn.N.*`) or the module
  /// layout (`transformers.N.*`), optionally under `matcher.` / `net.`. n_layers, widths, heads,
  /// input size and add_scale_ori come from the tensors; `config` gives the thresholds. Without
  /// token-confidence heads early exit is off; without every layer's assignment head pruning is
  /// off. InputError naming `file` for a missing or misshapen tensor.
  static std::unique_ptr<LightGlue> fromStateDict(const StateDict& dict, const std::filesystem::path& file,
                                                  const LightGlueConfig& thresholds);
  /// A torch checkpoint (loadCheckpoint) or an ONNX export (`.onnx`, LighterGlue's layout).
  static std::unique_ptr<LightGlue> fromFile(const std::filesystem::path& file, const LightGlueConfig& thresholds);
  /// The official key names and shapes of `config` in the released layout (for checks and tests).
  static std::vector<std::pair<std::string, std::vector<int64_t>>> parameterShapes(const LightGlueConfig& config);

  const LightGlueConfig& config() const { return config_; }
  /// Early exit / pruning may be switched off after loading (-1); they cannot be switched on when
  /// the file lacks the heads they need (then they stay off).
  void setAdaptive(double depth_confidence, double width_confidence);
  bool hasConfidenceHeads() const { return !token_.empty(); }

  /// Matches each pair (`pairs[p].first` against `.second`). Images with fewer than 2 keypoints give
  /// an empty result. `trace` records pair 0's layers.
  std::vector<LightGlueResult> match(const std::vector<std::pair<LightGlueImage, LightGlueImage>>& pairs,
                                     LightGlueTrace* trace = nullptr) const;

  struct Linear {
    torch::Tensor wt, b;  ///< weight transposed [in, out] (contiguous, for addmm), bias [out]
    torch::Tensor apply(const torch::Tensor& x2d) const;
  };
  /// x + ffn([x, out_proj(ctx)]) with out_proj folded into the FFN's first linear layer:
  /// W0 [x | m] = W0x x + (W0m Wout) ctx + (b0 + W0m bout).
  struct Ffn {
    Linear in_x;         ///< W0x^T, folded bias
    torch::Tensor in_c;  ///< (W0m Wout)^T [d, 2d]
    Linear l3;
    torch::Tensor ln_w, ln_b;
  };
  struct Layer {
    Linear wqkv;  ///< self: q, k, v rows regrouped (see lightglue.cpp), q scaled
    Ffn self_ffn;
    Linear to_qk, to_v;  ///< cross: to_qk scaled by head_dim^-1/4
    Ffn cross_ffn;
  };
  struct Head {
    Linear final_proj;  ///< scaled by d^-1/4
    Linear matchability;
    bool present = false;
  };

 private:
  LightGlue() = default;
  torch::Tensor layerForward(int layer, const torch::Tensor& x, const torch::Tensor& cos, const torch::Tensor& sin,
                             const torch::Tensor& key_bias, int pairs) const;
  LightGlueResult assign(int layer, const torch::Tensor& d0, const torch::Tensor& d1, const torch::Tensor& ind0,
                         const torch::Tensor& ind1) const;

  LightGlueConfig config_;
  std::filesystem::path file_;
  bool has_input_proj_ = false;
  Linear input_proj_;
  torch::Tensor wr_t_;  ///< positional encoding Wr^T [2 or 4, head_dim/2]
  std::vector<Layer> layers_;
  std::vector<Head> heads_;    ///< log_assignment per layer (only the last is required)
  std::vector<Linear> token_;  ///< token_confidence per layer but the last (empty = none)
};

/// ONNX LighterGlue export (named initializers + transposed `onnx::MatMul_*` weights named by
/// their consuming MatMul node) -> the module layout (`transformers.N.*`, `log_assignment.N.*`).
StateDict lightGlueStateDictFromOnnx(const std::filesystem::path& file);

}  // namespace dlvins::dnn
