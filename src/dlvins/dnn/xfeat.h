#pragma once
/// \file
/// XFeat (Potje et al., CVPR 2024): the official XFeatModel of verlab/accelerated_features
/// (modules/model.py) and the sparse keypoint selection of its `detectAndCompute`. Internal to dnn/.
///
/// Weights: the official `xfeat.pt` layout (conv + BatchNorm2d(affine=False) running statistics;
/// `fine_matcher.*` is ignored) or ../shared/models/xfeat/xfeat_bnfused_from_onnx.pt (the same keys,
/// BatchNorm as identity plus shift). BatchNorm is folded into the convolutions at load time.
///
/// Selection (detectAndCompute defaults): softmax over the 65 keypoint logits, dustbin dropped,
/// 8x8 cells shuffled back to full resolution; NMS = 5x5 local maximum and heat > 0.05; score =
/// heat (nearest) x reliability heatmap (bilinear), sampled as the official InterpolateSparse2d
/// does (grid 2x/(W-1)-1, align_corners=false); descriptors = the 64-d feature map L2-normalised,
/// sampled bicubically at the keypoints, L2-normalised again.

#include <filesystem>
#include <utility>
#include <vector>

#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/network.h"
#include "dlvins/dnn/onednn_convnet.h"
#include "dlvins/dnn/xfeat_stem.h"

namespace dlvins::dnn {

class XFeat final : public KeypointNetwork {
 public:
  /// Official key names and shapes of the weights XFeatModel needs (BatchNorm buffers included).
  static std::vector<std::pair<std::string, std::vector<int64_t>>> parameterShapes();
  /// InputError naming `file` and the key for a missing tensor or a wrong shape.
  XFeat(const StateDict& weights, const std::filesystem::path& file);
  static std::unique_ptr<XFeat> fromFile(const std::filesystem::path& file);

  std::string name() const override { return "xfeat"; }
  PreprocessSpec preprocessing() const override { return {1, 8, 32, OfficialPreprocess::ResizeToGrid}; }
  int descriptorDim() const override { return 64; }
  void to(const torch::Device& device) override;
  std::vector<Detections> detect(const torch::Tensor& batch, bool with_descriptors) override;
  torch::Tensor describe(int b, const torch::Tensor& keypoints) override;

  /// The raw network outputs of XFeatModel.forward: feats [B,64,H/8,W/8], keypoint logits
  /// [B,65,H/8,W/8], reliability heatmap [B,1,H/8,W/8].
  struct Outputs {
    torch::Tensor feats, logits, heatmap;
  };
  Outputs forward(const torch::Tensor& x);
  /// Softmax over the 65 channels, dustbin dropped, cells to pixels: [B,1,H,W].
  static torch::Tensor keypointHeatmap(const torch::Tensor& logits);
  /// The official _unfold2d(x, 8): [B,1,H,W] -> [B,64,H/8,W/8], channel 8*r+s = pixel (8i+r, 8j+s).
  static torch::Tensor unfold8(const torch::Tensor& x);
  /// keypointHeatmap + NMS fused (what detect uses): the heat of one image's logits ([65, H/8, W/8],
  /// CPU) into `heat()` and its peaks as (y, x) pairs, in row-major order.
  void selectCandidates(const torch::Tensor& logits_b, int h, int w, std::vector<int64_t>& yx);
  const std::vector<float>& heat() const { return heat_buffer_; }
  /// Channels-last memory format in the backbone, LibTorch's or the oneDNN graph's (default on;
  /// measured faster on CPU); off: plain NCHW in LibTorch, 16-channel blocks in oneDNN.
  void setChannelsLast(bool on) { channels_last_ = on; }
  /// On CPU, where the build has oneDNN (default on): the fused stem (setFusedStem) and two oneDNN
  /// graphs, the backbone from block2 with the heads, and the keypoint head on the normalised
  /// image (fused activations and sums, buffers reused across frames); off: the LibTorch layers.
  void setOneDnn(bool on) { onednn_ = on; }
  /// With oneDNN: block1 + skip1 by our fused streaming kernels (XFeatStem; default on), the rest
  /// by oneDNN; off: the whole network in the oneDNN graph.
  void setFusedStem(bool on) { fused_stem_ = on; }
  /// "onednn" or "libtorch": the path forward() takes for a CPU input.
  std::string implementation() const;

 private:
  struct Conv {
    torch::Tensor weight, bias;
    int stride = 1, padding = 0;
    bool relu = true;
  };
  torch::Tensor run(const std::vector<Conv>& block, torch::Tensor x) const;
  bool usesOneDnn() const;
  /// The oneDNN graph and the indices of its feats, heatmap and logits layers. With `from_stem`,
  /// it starts at block2 on the stem's output and has no keypoint head (no logits index).
  std::vector<ConvNetLayer> graphLayers(bool from_stem, std::vector<int>& outputs) const;
  /// The keypoint head on the image (its last layer gives the logits).
  std::vector<ConvNetLayer> keypointGraphLayers() const;

  std::vector<Conv> block1_, block2_, block3_, block4_, block5_, fusion_, heat_head_, kp_head_;
  Conv skip_;
  bool channels_last_ = true;
  bool onednn_ = true;
  bool fused_stem_ = true;
  std::unique_ptr<OneDnnConvNet> graph_;     // made on the first oneDNN forward
  std::unique_ptr<OneDnnConvNet> kp_graph_;  // the keypoint head, when the stem runs block1
  std::unique_ptr<XFeatStem> stem_;
  std::vector<int> graph_outputs_;
  OneDnnConvNet::Layout graph_layout_ = OneDnnConvNet::Layout::Blocked;
  bool graph_from_stem_ = false;
  // Last detect(): the normalised feature map and the input size (for the sampling grid).
  torch::Tensor feats_;
  std::vector<uint64_t> sort_buf_;                     // detect's packed sort keys, reused across frames
  std::vector<float> winmax_buffer_, scratch_buffer_;  // the NMS's window maxima and its scratch
  std::vector<float> heat_buffer_;                     // full-resolution keypoint heat, reused across frames
  int in_h_ = 0, in_w_ = 0;
};

}  // namespace dlvins::dnn
