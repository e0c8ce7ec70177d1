#pragma once
/// \file
/// Building blocks shared by the ALIKED and RaCo networks (internal to dnn/, includes torch):
/// convolutions with BatchNorm folded in, the deformable 3x3 convolution (torchvision's
/// deform_conv2d semantics, written with grid_sample), SuperPoint-style iterated NMS (whose
/// separable max filter XFeat's NMS uses too), and the per-image result type.

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <torch/types.h>

#include "dlvins/dnn/checkpoint.h"

namespace dlvins::dnn {

/// Optional per-stage process CPU times (name, milliseconds) that the encoders append to, for profiling
/// benchmarks; nullptr = not recorded (no cost).
using StageTimes = std::vector<std::pair<const char*, double>>;

/// The profiling clock [ns]: process CPU time (all threads), or the wall clock with
/// DLVINS_WALL_CLOCK=1 (a stage's latency with several threads, their waits included).
int64_t profileClockNs();

/// Appends the profiling clock's time since the previous mark (or construction) to `times` when
/// it is not null.
class StageClock {
 public:
  explicit StageClock(StageTimes* times);
  void mark(const char* name);

 private:
  StageTimes* times_;
  int64_t last_ns_ = 0;
};

/// What a detector/descriptor network returns for one image of a batch. Coordinates are in the
/// pixel frame of the network's input tensor ((0,0) = centre of its top-left pixel).
struct NetFeatures {
  torch::Tensor keypoints;    ///< [N, 2] float (x, y), best first
  torch::Tensor scores;       ///< [N] float in [0, 1]
  torch::Tensor descriptors;  ///< [N, D] float, rows L2-normalised; undefined when not computed
  torch::Tensor covariances;  ///< [N, 2, 2] float pixel^2 covariances; undefined unless predicted
};

/// The part of an input tensor that holds the image (the rest is padding): keypoints are only
/// detected inside it and features outside it read as zero, as if the network had run on the
/// unpadded image (what the official code's InputPadder.unpad achieves).
struct ImageRegion {
  int x0 = 0;
  int y0 = 0;
  int width = 0;  ///< 0 = the whole tensor
  int height = 0;
};

/// A convolution with its BatchNorm (if any) folded in: y = conv(x, weight) + bias.
struct ConvUnit {
  torch::Tensor weight;  ///< [O, I, k, k]
  torch::Tensor bias;    ///< [O] (zeros when the layer has none)
  int64_t padding = 0;
  void to(const torch::Device& device);
};

/// The encoders' kernels on a CPU tensor: oneDNN on channels-last data and our vector loops. On
/// any other device (CUDA), or on the CPU with `setPortableKernels(true)` (for tests: the path a
/// GPU takes, checked on a CPU), plain ATen ops (at::conv2d, grid_sample, upsample_bilinear2d, ...).
/// Keypoint selection and descriptor sampling always run on the CPU (the networks move their
/// dense outputs there first).
void setPortableKernels(bool on);
bool portableKernels();
/// Whether `x` takes the CPU fast kernels: on the CPU and not portableKernels().
bool fastKernels(const torch::Tensor& x);

/// Reads checkpoint tensors, each checked by name and shape (InputError naming the key).
class TensorReader {
 public:
  TensorReader(const StateDict& dict, std::filesystem::path file, std::string prefix = {})
      : dict_(dict), file_(std::move(file)), prefix_(std::move(prefix)) {}
  torch::Tensor get(const std::string& key, const std::vector<int64_t>& shape) const;
  /// conv `conv_key`.weight [o, i, k, k] (+ .bias when `bias`), followed by BatchNorm `bn_key`
  /// (weight, bias, running_mean, running_var [o]; "" = none), folded.
  ConvUnit conv(const std::string& conv_key, int64_t o, int64_t i, int64_t k, bool bias, const std::string& bn_key,
                int64_t padding) const;
  const std::filesystem::path& file() const { return file_; }

 private:
  const StateDict& dict_;
  std::filesystem::path file_;
  std::string prefix_;
};

/// conv2d of `x` with the folded layer.
torch::Tensor applyConv(const torch::Tensor& x, const ConvUnit& c);

/// Deformable 3x3 convolution, stride 1, padding 1, no modulation mask, as torchvision's
/// deform_conv2d: output(p) = sum_k w_k * x(p + p_k + offset_k(p)) with bilinear sampling and zero
/// outside. `offset` is [B, 18, H, W] with (dy, dx) for kernel tap k = 3 * row + col in channels
/// 2k, 2k+1. `weight` is [O, C, 3, 3], `bias` [O].
torch::Tensor deformConv3x3(const torch::Tensor& x, const torch::Tensor& offset, const torch::Tensor& weight,
                            const torch::Tensor& bias);

/// ALIKED's DCN layer: offsets from a regular 3x3 conv, clamped to +-max(H, W)/4, then
/// deformConv3x3 with the (BN-folded) main weights.
struct DeformUnit {
  ConvUnit offset;            ///< 3x3 conv C -> 18, bias
  ConvUnit main;              ///< [O, C, 3, 3] + folded BN
  torch::Tensor weight_cols;  ///< main.weight as [(tap, c), O] for the channels-last path
  void prepare();
  void to(const torch::Device& device);
  torch::Tensor forward(const torch::Tensor& x, StageTimes* times = nullptr) const;
};

/// deformConv3x3 as a bilinear im2col over channels-last pixels followed by one matrix product
/// (the fast path; `weight_cols` from DeformUnit::prepare). Returns a channels-last tensor.
torch::Tensor deformConv3x3ChannelsLast(const torch::Tensor& x, const torch::Tensor& offset,
                                        const torch::Tensor& weight_cols, const torch::Tensor& bias,
                                        StageTimes* times = nullptr);

/// acc += sum over `levels` of upsample_bilinear2d(level, acc's size, align_corners=True), in one
/// pass (no upsampled map is built). `acc` is a channels-last float [B, C, H, W]; each level
/// [B, C, h, w] (any layout).
void addUpsampled(torch::Tensor& acc, const std::vector<torch::Tensor>& levels);

/// out = the maximum over each pixel's (2r+1)^2 window of the h x w float map `in` (values
/// outside the map ignored, as max_pool2d's -inf padding); separable, vectorised, rows split over
/// the intra-op threads. `tmp` has the map's size. Also XFeat's 5x5 NMS window.
void separableMaxFilter(const float* in, float* out, float* tmp, int64_t h, int64_t w, int64_t r);

/// SELU in place on a float tensor that is contiguous in some memory format (else at::selu_):
/// a vectorised exp (Cephes polynomial, ~1 ulp) with AVX-512/AVX2 clones; equals at::selu_ up to
/// float rounding.
torch::Tensor& seluInPlaceFast(torch::Tensor& x);

/// A stack of 3x3 convolutions (padding 1, stride 1) with few channels, each followed by SELU
/// (the last by a sigmoid), on a channels-last [B, C, H, W] map to which SELU is applied first:
/// ALIKED's score head after its first 1x1 conv. Planar row loops: oneDNN pads channel counts
/// of 1-8 to blocks of 16 and wastes most of its work on them. Returns [B, O_last, H, W].
torch::Tensor smallConvStack(const torch::Tensor& x, const std::vector<const ConvUnit*>& convs);

/// Iterated NMS of a [B, 1, H, W] score map (SuperPoint / ALIKED's simple_nms): keeps local maxima
/// in (2r+1)^2 windows, then twice re-admits maxima of what the kept points do not suppress.
/// Plain loops with separable max filters; simpleNmsReference is the official op sequence.
torch::Tensor simpleNms(const torch::Tensor& scores, int radius);
torch::Tensor simpleNmsReference(const torch::Tensor& scores, int radius);

/// Bilinear lookup of a [C, H, W] map at pixel positions `xy` [P, 2] (align_corners=True pixel
/// frame, zero outside): [P, C].
torch::Tensor sampleBilinear(const torch::Tensor& map, const torch::Tensor& xy);

/// The multi-scale concatenation [x1, up(x2), up(x3), up(x4)] (bilinear, align_corners=True, to
/// x1's size) read at integer pixels `xy` [P, 2] (long, clamped into the map) without building it:
/// [P, 4 * q]. x1 is [q, H, W], the others [q, h_l, w_l].
torch::Tensor pyramidFeatures(const torch::Tensor& x1, const std::vector<torch::Tensor>& levels,
                              const torch::Tensor& xy);

}  // namespace dlvins::dnn
