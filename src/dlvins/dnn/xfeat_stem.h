#pragma once
/// \file
/// XFeat's first stage, `block1(x) + skip1(x)` of XFeatModel.forward, as one streaming pass over the
/// image. block1 is four 3x3 convolutions (1 -> 4, 4 -> 8 stride 2, 8 -> 8, 8 -> 24 stride 2; each
/// BatchNorm-folded with ReLU) and skip1 is AvgPool2d(4, 4) + a 1x1 convolution (1 -> 24).
///
/// Why its own kernels: these layers have so few channels that a library convolution is bound by
/// memory (oneDNN: 3.2 ms of XFeat's 12.4 ms graph at 752x480, for 0.26 GFLOP; the full-resolution
/// 4-channel map alone is 5.8 MB). Here each worker walks its band of output rows top to bottom
/// and keeps only four rows of every intermediate map in rings (about 180 KB: cache-resident), so
/// nothing but the image and the output touches memory.
///
/// Layout: an intermediate row of width W is stored de-interleaved, its odd columns (after one
/// zero column standing for column -1) and then its even columns (followed by a zero for column
/// W). A stride-1 3x3 convolution then reads four contiguous vectors per input row for L even
/// and L odd outputs, and a stride-2 one reads three for L outputs, with no gathers. Rows are
/// vectorised L pixels at a time: GCC vectors of one register, L = 16 (AVX-512), 8 (AVX2) or 4,
/// chosen by the CPU (DLVINS_LANE_DISPATCH, vector_clones.h).
///
/// The instance norm is applied as rows are read (one pass over the image for its statistics,
/// none for the normalised copy). Sums run in another order than LibTorch's or oneDNN's: outputs agree to float
/// rounding, not to the bit. Internal to dnn/ (includes torch).
#include <utility>
#include <vector>

#include <torch/types.h>

namespace dlvins::dnn {

class XFeatStem {
 public:
  /// `block1`: the four convolutions' weights [out, in, 3, 3] and biases [out] (BatchNorm folded);
  /// `skip_weight` [24, 1, 1, 1] and `skip_bias` [24]. std::invalid_argument on other shapes.
  XFeatStem(const std::vector<std::pair<torch::Tensor, torch::Tensor>>& block1, const torch::Tensor& skip_weight,
            const torch::Tensor& skip_bias);

  /// image: [B, 1, H, W] float on the CPU, H and W multiples of 4. Applies XFeatModel's
  /// InstanceNorm2d(1) first (per image: mean and biased variance, eps 1e-5; sums in double) and
  /// writes the normalised image x to `normalized` ([B, 1, H, W], for the keypoint head).
  /// Returns block1(x) + skip1(x): [B, 24, H/4, W/4] float in channels-last memory format, split by
  /// rows over the intra-op threads. Both tensors' memory is reused by the next call.
  torch::Tensor run(const torch::Tensor& image, torch::Tensor& normalized);

 private:
  // One task's rings of four de-interleaved rows per map and its pooled-image row.
  struct Scratch {
    std::vector<float> in, l0, l1, l2, avg;
  };
  std::vector<float> w_[4], b_[4], skip_w_, skip_b_;
  std::vector<Scratch> scratch_;  // one per task (image x band)
  std::vector<float> zeros_;      // stands for every row outside the maps (zero padding)
  torch::Tensor out_, normalized_;
};

}  // namespace dlvins::dnn
