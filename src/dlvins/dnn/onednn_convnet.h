#pragma once
/// \file
/// Small convolution networks (convs with fused ReLU / sigmoid / residual sums, pooling, bilinear
/// resizes, branches) run through oneDNN's own API: Debian's libdnnl, the same library LibTorch runs its CPU
/// convolutions on. ATen only reaches oneDNN's direct convolution; this calls its Winograd F(4x4, 3x3) kernels, which
/// need 2.25x fewer multiplications for 3x3 layers (measured here: 64->64 at 752x480 in 44 ms against 69 ms direct, 2
/// threads), and fuses each ReLU into its convolution. Primitives, reordered weights and every intermediate buffer are
/// made once per input shape and reused across frames.
///
/// Built when CMake finds oneDNN (libdnnl-dev); otherwise `oneDnnConvNetAvailable()` is false and
/// the callers keep their LibTorch path. Internal to dnn/ (includes torch). Not thread-safe.
#include <memory>
#include <string>
#include <vector>

#include <torch/types.h>

namespace dlvins::dnn {

/// Whether this build has the oneDNN path (and a CPU engine could be made).
bool oneDnnConvNetAvailable();

/// One layer: a 2-D convolution of an earlier layer's output (or the image), or a bilinear resize.
/// Per layer, in this order: [average-pool of the input], convolution or resize, [ReLU or
/// sigmoid], [+ another layer's output of the same shape], [2x2 max-pool]; everything after the
/// convolution is fused into it.
struct ConvNetLayer {
  enum class Op { Conv, Resize };
  torch::Tensor weight;   ///< Conv: [out, in, k, k] float (any device: copied)
  torch::Tensor bias;     ///< Conv: [out] float
  int input = -1;         ///< index of the layer whose output it reads (earlier in the list); -1 = the image
  bool relu = false;      ///< ReLU fused into the convolution
  bool pool2 = false;     ///< followed by a 2x2 max-pool of stride 2 (after the ReLU)
  bool winograd = false;  ///< 3x3 stride 1 only: Winograd where oneDNN has it for this CPU, else direct
  Op op = Op::Conv;
  int stride = 1;          ///< Conv: stride on both axes
  int padding = -1;        ///< Conv: zero padding on each side; -1 = k/2 (odd k: "same" at stride 1)
  int input_avg_pool = 1;  ///< Conv: > 1 average-pools the input first (kernel = stride = this)
  bool sigmoid = false;    ///< logistic function fused in (not with relu)
  int add = -1;            ///< >= 0: that earlier layer's output (same shape) is added after the activation
  int size_of = -1;        ///< Resize: to the output height and width of this earlier layer (bilinear,
                           ///< half-pixel centres: PyTorch's align_corners=False)
};

class OneDnnConvNet {
 public:
  /// Intermediate layouts: 16-channel blocks (nChw16c, what oneDNN's AVX-512 direct and Winograd
  /// kernels read best for 64+ channels) or channels-last (NHWC: its brgconv kernels, better for
  /// the few-channel layers of XFeat).
  enum class Layout { Blocked, ChannelsLast };
  /// Checks the shapes and the wiring (InputError); throws InputError when oneDNN is not built in.
  explicit OneDnnConvNet(std::vector<ConvNetLayer> layers, Layout layout = Layout::Blocked);
  ~OneDnnConvNet();
  OneDnnConvNet(const OneDnnConvNet&) = delete;
  OneDnnConvNet& operator=(const OneDnnConvNet&) = delete;

  /// Runs only the layers the requested `outputs` depend on, on `images` [B, C, H, W] (float; C the
  /// first layer's input channels; contiguous or channels-last, the latter read without a copy),
  /// intra-op threads as set by at::set_num_threads in this thread.
  /// Returns one dense float tensor [B, out, H', W'] per entry of `outputs`, in the graph's layout:
  /// contiguous (NCHW) for Blocked, torch's channels-last memory format (NHWC bytes, no reorder) for
  /// ChannelsLast.
  std::vector<torch::Tensor> run(const torch::Tensor& images, const std::vector<int>& outputs);

  /// oneDNN's implementation of layer i's convolution at the last run ("" if it did not run), e.g.
  /// "jit_wino_4x3:avx512_core" or "brgconv:avx512_core".
  std::string implementation(int layer) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dlvins::dnn
