#include "dlvins/dnn/xfeat.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include <ATen/Parallel.h>
#include <fmt/format.h>
#include <torch/nn/functional.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/aliked_ops.h"
#include "dlvins/dnn/vector_clones.h"
#include "dlvins/dnn/vector_math.h"

namespace dlvins::dnn {
namespace {

namespace F = torch::nn::functional;

// One BasicLayer (conv without bias, BatchNorm2d(affine=False), ReLU) or a plain conv with bias.
struct LayerSpec {
  std::string prefix;  // e.g. "block1.0" (BasicLayer) or "block_fusion.2" (plain conv)
  int in, out, kernel, stride, padding;
  bool basic;
};

const std::vector<std::pair<std::string, std::vector<LayerSpec>>>& architecture() {
  const auto basic = [](std::string block, int idx, int in, int out, int k, int stride) {
    return LayerSpec{block + "." + std::to_string(idx), in, out, k, stride, k == 3 ? 1 : 0, true};
  };
  const auto plain = [](std::string block, int idx, int in, int out) {
    return LayerSpec{block + "." + std::to_string(idx), in, out, 1, 1, 0, false};
  };
  static const std::vector<std::pair<std::string, std::vector<LayerSpec>>> arch = {
      {"block1",
       {basic("block1", 0, 1, 4, 3, 1), basic("block1", 1, 4, 8, 3, 2), basic("block1", 2, 8, 8, 3, 1),
        basic("block1", 3, 8, 24, 3, 2)}},
      {"block2", {basic("block2", 0, 24, 24, 3, 1), basic("block2", 1, 24, 24, 3, 1)}},
      {"block3",
       {basic("block3", 0, 24, 64, 3, 2), basic("block3", 1, 64, 64, 3, 1), basic("block3", 2, 64, 64, 1, 1)}},
      {"block4",
       {basic("block4", 0, 64, 64, 3, 2), basic("block4", 1, 64, 64, 3, 1), basic("block4", 2, 64, 64, 3, 1)}},
      {"block5",
       {basic("block5", 0, 64, 128, 3, 2), basic("block5", 1, 128, 128, 3, 1), basic("block5", 2, 128, 128, 3, 1),
        basic("block5", 3, 128, 64, 1, 1)}},
      {"block_fusion",
       {basic("block_fusion", 0, 64, 64, 3, 1), basic("block_fusion", 1, 64, 64, 3, 1),
        plain("block_fusion", 2, 64, 64)}},
      {"heatmap_head",
       {basic("heatmap_head", 0, 64, 64, 1, 1), basic("heatmap_head", 1, 64, 64, 1, 1),
        plain("heatmap_head", 2, 64, 1)}},
      {"keypoint_head",
       {basic("keypoint_head", 0, 64, 64, 1, 1), basic("keypoint_head", 1, 64, 64, 1, 1),
        basic("keypoint_head", 2, 64, 64, 1, 1), plain("keypoint_head", 3, 64, 65)}},
      {"skip1", {plain("skip1", 1, 1, 24)}},
  };
  return arch;
}

constexpr double kBnEps = 1e-5;    // nn.BatchNorm2d default
constexpr double kNormEps = 1e-5;  // nn.InstanceNorm2d default
constexpr float kNmsThreshold = 0.05f;
constexpr int kNmsKernel = 5;

/// Sampling positions as InterpolateSparse2d builds them: 2 * x / (W - 1) - 1 ([1, N, 1, 2]).
torch::Tensor officialGrid(const torch::Tensor& xy, int h, int w) {
  const auto denom = torch::tensor({static_cast<float>(w - 1), static_cast<float>(h - 1)}, xy.options());
  return (xy.to(torch::kFloat32) / denom * 2.0f - 1.0f).view({1, -1, 1, 2});
}

// F.grid_sample(..., mode, padding_mode="zeros", align_corners=False); modes as ATen numbers them.
enum class Sampling : int64_t { Bilinear = 0, Nearest = 1, Bicubic = 2 };
torch::Tensor sample(const torch::Tensor& map, const torch::Tensor& xy, int h, int w, Sampling mode) {
  return torch::grid_sampler(map, officialGrid(xy, h, w), static_cast<int64_t>(mode), 0, false);
}

/// One row of 8x8 cells: the softmax of each cell's 65 logits (`logits`: wc cells x 65, dustbin
/// last), the 64 probabilities written to their pixels (channel c of cell j to row c / 8, column
/// 8j + c % 8 of the 8 heat rows at `heat`, `w` apart). exp(l - max) / sum, as ATen's softmax,
/// with our vector exp (~1 ulp): probabilities agree with ATen's to float rounding.
template <int L>
DLVINS_LANE_KERNEL void cellSoftmaxRowImpl(const float* logits, int64_t wc, float* heat, int64_t w) {
  using V = typename Lanes<L>::F;
  constexpr int kQ = 64 / L;
  for (int64_t j = 0; j < wc; ++j) {
    const float* l = logits + j * 65;
    V e[kQ];
    for (int q = 0; q < kQ; ++q) std::memcpy(&e[q], l + L * q, sizeof(V));
    V mv = e[0];
    for (int q = 1; q < kQ; ++q) mv = mv > e[q] ? mv : e[q];
    float lanes[L];
    std::memcpy(lanes, &mv, sizeof(V));
    float m = l[64];
    for (int k = 0; k < L; ++k) m = std::max(m, lanes[k]);
    V sv{};
    for (int q = 0; q < kQ; ++q) {
      e[q] -= m;
      expNonPositive<L>(e[q]);
      sv += e[q];
    }
    std::memcpy(lanes, &sv, sizeof(V));
    float sum = std::exp(l[64] - m);
    for (int k = 0; k < L; ++k) sum += lanes[k];
    const float inv = 1.0f / sum;
    float p[64];
    for (int q = 0; q < kQ; ++q) {
      const V pq = e[q] * inv;
      std::memcpy(p + L * q, &pq, sizeof(V));
    }
    for (int r = 0; r < 8; ++r) std::memcpy(heat + r * w + 8 * j, p + 8 * r, 8 * sizeof(float));
  }
}
DLVINS_LANE_DISPATCH(cellSoftmaxRow, (const float* logits, int64_t wc, float* heat, int64_t w), (logits, wc, heat, w))

/// flags[x] = row[x] is a peak: above the threshold and not below its window's maximum.
DLVINS_VECTOR_CLONES void peakFlags(uint8_t* __restrict flags, const float* __restrict row,
                                    const float* __restrict winmax, float threshold, int w) {
  for (int x = 0; x < w; ++x) flags[x] = static_cast<uint8_t>((row[x] > threshold) & (row[x] >= winmax[x]));
}

/// The peaks of heat row y ((y, x) pairs appended in order), given its window maxima.
/// `flags` has w + 8 bytes, the last 8 zero (read 8 at a time).
void peaksOfRow(const float* row, const float* winmax, int y, int w, float threshold, uint8_t* flags,
                std::vector<int64_t>& out) {
  peakFlags(flags, row, winmax, threshold, w);
  for (int x = 0; x < w; x += 8) {
    uint64_t chunk;
    std::memcpy(&chunk, flags + x, sizeof chunk);
    if (!chunk) continue;
    for (int k = x; k < std::min(w, x + 8); ++k)
      if (flags[k]) {
        out.push_back(y);
        out.push_back(k);
      }
  }
}

/// Appends conv `c` (XFeat's Conv) reading layer `input` to a oneDNN graph; returns its index.
template <class ConvT>
int appendConv(std::vector<ConvNetLayer>& g, const ConvT& c, int input) {
  ConvNetLayer l;
  l.weight = c.weight.contiguous();
  l.bias = c.bias;
  l.input = input;
  l.relu = c.relu;
  l.stride = c.stride;
  l.padding = c.padding;
  g.push_back(std::move(l));
  return static_cast<int>(g.size()) - 1;
}

}  // namespace

std::vector<std::pair<std::string, std::vector<int64_t>>> XFeat::parameterShapes() {
  std::vector<std::pair<std::string, std::vector<int64_t>>> out;
  for (const auto& [block, layers] : architecture())
    for (const auto& l : layers) {
      if (l.basic) {
        out.push_back({l.prefix + ".layer.0.weight", {l.out, l.in, l.kernel, l.kernel}});
        out.push_back({l.prefix + ".layer.1.running_mean", {l.out}});
        out.push_back({l.prefix + ".layer.1.running_var", {l.out}});
      } else {
        out.push_back({l.prefix + ".weight", {l.out, l.in, l.kernel, l.kernel}});
        out.push_back({l.prefix + ".bias", {l.out}});
      }
    }
  return out;
}

XFeat::XFeat(const StateDict& weights, const std::filesystem::path& file) {
  torch::NoGradGuard no_grad;
  for (const auto& [block, layers] : architecture()) {
    std::vector<Conv> convs;
    for (const auto& l : layers) {
      Conv c;
      c.stride = l.stride;
      c.padding = l.padding;
      if (l.basic) {
        const auto w = requireTensor(weights, l.prefix + ".layer.0.weight", {l.out, l.in, l.kernel, l.kernel}, file)
                           .to(torch::kFloat32);
        const auto mean = requireTensor(weights, l.prefix + ".layer.1.running_mean", {l.out}, file).to(torch::kFloat32);
        const auto var = requireTensor(weights, l.prefix + ".layer.1.running_var", {l.out}, file).to(torch::kFloat32);
        if ((var < 0).any().item<bool>())
          throw InputError("negative BatchNorm variance", {file.string(), 0, l.prefix + ".layer.1.running_var"});
        // BN(conv(x)) = (conv(x) - mean) / sqrt(var + eps): fold into the conv.
        const auto inv = (var + kBnEps).rsqrt();
        c.weight = (w * inv.view({-1, 1, 1, 1})).contiguous();
        c.bias = (-mean * inv).contiguous();
        c.relu = true;
      } else {
        c.weight = requireTensor(weights, l.prefix + ".weight", {l.out, l.in, l.kernel, l.kernel}, file)
                       .to(torch::kFloat32)
                       .contiguous();
        c.bias = requireTensor(weights, l.prefix + ".bias", {l.out}, file).to(torch::kFloat32).contiguous();
        c.relu = false;
      }
      if (!torch::isfinite(c.weight).all().item<bool>() || !torch::isfinite(c.bias).all().item<bool>())
        throw InputError("non-finite weights", {file.string(), 0, l.prefix});
      convs.push_back(std::move(c));
    }
    if (block == "block1")
      block1_ = std::move(convs);
    else if (block == "block2")
      block2_ = std::move(convs);
    else if (block == "block3")
      block3_ = std::move(convs);
    else if (block == "block4")
      block4_ = std::move(convs);
    else if (block == "block5")
      block5_ = std::move(convs);
    else if (block == "block_fusion")
      fusion_ = std::move(convs);
    else if (block == "heatmap_head")
      heat_head_ = std::move(convs);
    else if (block == "keypoint_head")
      kp_head_ = std::move(convs);
    else
      skip_ = std::move(convs.front());
  }
}

std::unique_ptr<XFeat> XFeat::fromFile(const std::filesystem::path& file) {
  return std::make_unique<XFeat>(loadCheckpoint(file), file);
}

void XFeat::to(const torch::Device& device) {
  for (auto* block : {&block1_, &block2_, &block3_, &block4_, &block5_, &fusion_, &heat_head_, &kp_head_})
    for (auto& c : *block) {
      c.weight = c.weight.to(device);
      c.bias = c.bias.to(device);
    }
  skip_.weight = skip_.weight.to(device);
  skip_.bias = skip_.bias.to(device);
  if (channels_last_ && device.is_cpu())
    for (auto* block : {&block1_, &block2_, &block3_, &block4_, &block5_, &fusion_, &heat_head_, &kp_head_})
      for (auto& c : *block) c.weight = c.weight.contiguous(torch::MemoryFormat::ChannelsLast);
}

torch::Tensor XFeat::run(const std::vector<Conv>& block, torch::Tensor x) const {
  for (const auto& c : block) {
    x = torch::conv2d(x, c.weight, c.bias, c.stride, c.padding);
    if (c.relu) x = torch::relu_(x);
  }
  return x;
}

torch::Tensor XFeat::unfold8(const torch::Tensor& x) { return torch::pixel_unshuffle(x, 8); }

torch::Tensor XFeat::keypointHeatmap(const torch::Tensor& logits) {
  const auto p = torch::softmax(logits, 1).narrow(1, 0, 64);
  return torch::pixel_shuffle(p, 8);
}

bool XFeat::usesOneDnn() const { return onednn_ && oneDnnConvNetAvailable(); }

std::string XFeat::implementation() const { return usesOneDnn() ? "onednn" : "libtorch"; }

// XFeatModel.forward as one graph (or, from the stem, all but block1, skip1 and the keypoint head).
std::vector<ConvNetLayer> XFeat::graphLayers(bool from_stem, std::vector<int>& outputs) const {
  std::vector<ConvNetLayer> g;
  const auto add = [&](const Conv& c, int input) { return appendConv(g, c, input); };
  const auto chain = [&](const std::vector<Conv>& block, int input) {
    for (const auto& c : block) input = add(c, input);
    return input;
  };
  // x1 + skip1(avgpool4(x)): the sum fused into block1's last layer (oneDNN has only a reference
  // kernel for a 1-channel 1x1 convolution with a fused sum: 140 ms). The 1x1 convolution of the
  // one-channel 4x4 average is a 4x4 stride-4 convolution with weights w / 16 (oneDNN's pooling of
  // a one-channel image is a plain-C kernel: 0.34 ms of 0.5).
  int sum1 = -1;  // the stem's output is the graph's input
  if (!from_stem) {
    Conv pooled_skip = skip_;
    pooled_skip.weight = (skip_.weight / 16.0f).expand({skip_.weight.size(0), 1, 4, 4}).contiguous();
    pooled_skip.stride = 4;
    pooled_skip.padding = 0;
    const int skip = add(pooled_skip, -1);
    const int x1 = chain({block1_.begin(), block1_.end() - 1}, -1);
    sum1 = add(block1_.back(), x1);
    g.back().add = skip;
  }
  const int x2 = chain(block2_, sum1);
  const int x3 = chain(block3_, x2);
  const int x4 = chain(block4_, x3);
  const int x5 = chain(block5_, x4);
  // x3 + up(x4) + up(x5), summed left to right as the official code does.
  int sum = x3;
  for (const int level : {x4, x5}) {
    ConvNetLayer up;
    up.op = ConvNetLayer::Op::Resize;
    up.input = level;
    up.size_of = x3;
    up.add = sum;
    g.push_back(std::move(up));
    sum = static_cast<int>(g.size()) - 1;
  }
  const int feats = chain(fusion_, sum);
  const int heat = chain(heat_head_, feats);
  g[static_cast<std::size_t>(heat)].sigmoid = true;
  outputs = {feats, heat};
  if (from_stem) return g;
  const auto kp = keypointGraphLayers();
  const int base = static_cast<int>(g.size());
  for (auto l : kp) {
    if (l.input >= 0) l.input += base;
    g.push_back(std::move(l));
  }
  outputs.push_back(static_cast<int>(g.size()) - 1);
  return g;
}

std::vector<ConvNetLayer> XFeat::keypointGraphLayers() const {
  std::vector<ConvNetLayer> g;
  const auto add = [&](const Conv& c, int input) { return appendConv(g, c, input); };
  // keypoint_head.0 (1x1 on _unfold2d(x, 8), channel 8r + s = pixel (8i + r, 8j + s)) is an 8x8
  // stride-8 convolution of the image with the same weights.
  Conv cells = kp_head_.front();
  cells.weight = cells.weight.reshape({cells.weight.size(0), 1, 8, 8});
  cells.stride = 8;
  cells.padding = 0;
  int logits = add(cells, -1);
  for (std::size_t i = 1; i < kp_head_.size(); ++i) logits = add(kp_head_[i], logits);
  return g;
}

XFeat::Outputs XFeat::forward(const torch::Tensor& input) {
  if (input.dim() != 4 || input.size(2) % 8 || input.size(3) % 8)
    throw InputError("XFeat input must be [B, C, H, W] with H, W multiples of 8", {"", 0, "image"});
  torch::Tensor x = input.size(1) == 1 ? input : input.mean(1, true);
  const bool stem = x.is_cpu() && usesOneDnn() && fused_stem_;  // normalises on its own
  if (!stem) {
    // InstanceNorm2d(1): per image, biased variance.
    const auto mean = x.mean({2, 3}, true);
    const auto var = x.var({2, 3}, /*unbiased=*/false, true);
    x = (x - mean) * (var + kNormEps).rsqrt();
  }
  if (x.is_cpu() && usesOneDnn()) {
    const auto layout = channels_last_ ? OneDnnConvNet::Layout::ChannelsLast : OneDnnConvNet::Layout::Blocked;
    if (!graph_ || graph_layout_ != layout || graph_from_stem_ != fused_stem_) {
      graph_ = std::make_unique<OneDnnConvNet>(graphLayers(fused_stem_, graph_outputs_), layout);
      kp_graph_ = fused_stem_ ? std::make_unique<OneDnnConvNet>(keypointGraphLayers(), layout) : nullptr;
      graph_layout_ = layout;
      graph_from_stem_ = fused_stem_;
    }
    Outputs o;
    if (fused_stem_) {
      if (!stem_) {
        std::vector<std::pair<torch::Tensor, torch::Tensor>> b1;
        for (const auto& c : block1_) b1.emplace_back(c.weight, c.bias);
        stem_ = std::make_unique<XFeatStem>(b1, skip_.weight, skip_.bias);
      }
      torch::Tensor normalized;
      const torch::Tensor x1 = stem_->run(x, normalized);
      auto out = graph_->run(x1, graph_outputs_);
      o.feats = std::move(out[0]);
      o.heatmap = std::move(out[1]);
      o.logits = std::move(kp_graph_->run(normalized, {static_cast<int>(kp_head_.size()) - 1})[0]);
    } else {
      auto out = graph_->run(x, graph_outputs_);
      o.feats = std::move(out[0]);
      o.heatmap = std::move(out[1]);
      o.logits = std::move(out[2]);
    }
    return o;
  }
  const auto fmt_ = channels_last_ && x.is_cpu() ? torch::MemoryFormat::ChannelsLast : torch::MemoryFormat::Contiguous;
  const torch::Tensor xs = x.contiguous(fmt_);
  const auto x1 = run(block1_, xs);
  const auto skip = torch::conv2d(torch::avg_pool2d(x, 4, 4), skip_.weight, skip_.bias).contiguous(fmt_);
  const auto x2 = run(block2_, x1 + skip);
  const auto x3 = run(block3_, x2);
  const auto x4 = run(block4_, x3);
  const auto x5 = run(block5_, x4);
  const std::vector<int64_t> size3 = {x3.size(2), x3.size(3)};
  const auto up = [&](const torch::Tensor& t) {
    return F::interpolate(t, F::InterpolateFuncOptions().size(size3).mode(torch::kBilinear).align_corners(false));
  };
  Outputs o;
  o.feats = run(fusion_, x3 + up(x4) + up(x5));
  o.heatmap = torch::sigmoid(run(heat_head_, o.feats));
  o.logits = run(kp_head_, unfold8(x).contiguous(fmt_));
  return o;
}

void XFeat::selectCandidates(const torch::Tensor& logits_b, int h, int w, std::vector<int64_t>& yx) {
  // get_kpts_heatmap + NMS of the official code: a softmax over each cell's 65 logits (dustbin
  // last), channel c written to pixel (8i + c/8, 8j + c%8), in one pass (cellSoftmaxRow); then
  // the pixels with heat > 0.05 that equal the maximum of their 5 x 5 window (clipped at the
  // border, as MaxPool2d's -inf padding), in row-major order (as nonzero()). Every pass (heat,
  // window maxima, peaks) is split by rows over the intra-op threads; the peaks of each row block
  // are joined in order.
  const int hc = h / 8, wc = w / 8;
  // [Hc, Wc, 65]: no copy when the logits come channels-last (the oneDNN graph's layout).
  const torch::Tensor cells = logits_b.permute({1, 2, 0}).contiguous();
  const float* lp = cells.data_ptr<float>();
  heat_buffer_.resize(static_cast<size_t>(h) * static_cast<size_t>(w));
  float* heat = heat_buffer_.data();
  at::parallel_for(0, hc, 4, [&](int64_t i0, int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) cellSoftmaxRow(lp + i * wc * 65, wc, heat + 8 * i * w, w);
  });
  const std::size_t n_px = static_cast<std::size_t>(h) * static_cast<std::size_t>(w);
  winmax_buffer_.resize(n_px);
  scratch_buffer_.resize(n_px);
  float* winmax = winmax_buffer_.data();
  separableMaxFilter(heat, winmax, scratch_buffer_.data(), h, w, kNmsKernel / 2);
  const int blocks = std::max(1, std::min(at::get_num_threads() * 4, h / 16));
  std::vector<std::vector<int64_t>> found(static_cast<std::size_t>(blocks));
  at::parallel_for(0, blocks, 1, [&](int64_t b0, int64_t b1) {
    std::vector<uint8_t> flags(static_cast<std::size_t>(w) + 8, 0);
    for (int64_t b = b0; b < b1; ++b) {
      auto& out = found[static_cast<std::size_t>(b)];
      out.clear();
      const int y0 = static_cast<int>(b * h / blocks), y1 = static_cast<int>((b + 1) * h / blocks);
      for (int y = y0; y < y1; ++y)
        peaksOfRow(heat + static_cast<int64_t>(y) * w, winmax + static_cast<int64_t>(y) * w, y, w, kNmsThreshold,
                   flags.data(), out);
    }
  });
  yx.clear();
  for (const auto& f : found) yx.insert(yx.end(), f.begin(), f.end());
}

std::vector<Detections> XFeat::detect(const torch::Tensor& batch, bool with_descriptors) {
  const Outputs o = forward(batch);
  const int h = static_cast<int>(batch.size(2)), w = static_cast<int>(batch.size(3));
  in_h_ = h;
  in_w_ = w;
  // NCHW (a copy of the graph's channels-last map): bicubic grid_sample rounds differently on
  // channels-last input, and the descriptors would change in their last bits.
  feats_ = with_descriptors ? F::normalize(o.feats.contiguous(), F::NormalizeFuncOptions().dim(1)) : torch::Tensor();
  const torch::Tensor logits = o.logits.to(torch::kCPU);
  const auto reliability = o.heatmap.contiguous();
  std::vector<Detections> out;
  std::vector<int64_t> yx_buf;
  for (int64_t b = 0; b < batch.size(0); ++b) {
    selectCandidates(logits[b], h, w, yx_buf);
    const int64_t n = static_cast<int64_t>(yx_buf.size() / 2);
    Detections d;
    if (n == 0) {
      d.keypoints = torch::zeros({0, 2}, batch.options());
      d.scores = torch::zeros({0}, batch.options());
      out.push_back(d);
      continue;
    }
    const auto yx = torch::from_blob(yx_buf.data(), {n, 2}, torch::kInt64).to(batch.device());
    const auto xy = yx.flip({1}).to(torch::kFloat32);
    const auto heat = torch::from_blob(heat_buffer_.data(), {1, 1, h, w}, torch::kFloat32).to(batch.device());
    const auto k_heat = sample(heat, xy, h, w, Sampling::Nearest);
    const auto rel = sample(reliability[b].unsqueeze(0), xy, h, w, Sampling::Bilinear);
    const torch::Tensor scores = (k_heat * rel).view({-1}).to(torch::kCPU).contiguous();
    const float* sp = scores.data_ptr<float>();
    // A stable sort by descending score (torch.sort(stable=True, descending=True)), then the
    // positive scores. The official code marks the (0, 0) padding rows of its batched tensor with
    // -1; a genuine peak at (0, 0) gets the same treatment to match it. Sorted as one integer per
    // positive score: the bits of a positive float order as the float does, so (~bits << 32 | i)
    // ascending is the score descending with ties in index order (what a stable sort gives).
    sort_buf_.clear();
    for (int64_t i = 0; i < n; ++i) {
      const bool padding_row = yx_buf[2 * i] == 0 && yx_buf[2 * i + 1] == 0;
      if (padding_row || !(sp[i] > 0.0f)) continue;
      uint32_t bits;
      std::memcpy(&bits, &sp[i], sizeof bits);
      sort_buf_.push_back((static_cast<uint64_t>(~bits) << 32) | static_cast<uint64_t>(i));
    }
    std::sort(sort_buf_.begin(), sort_buf_.end());
    const auto valid = static_cast<int64_t>(sort_buf_.size());
    torch::Tensor kp = torch::empty({valid, 2}, torch::kFloat32), sc = torch::empty({valid}, torch::kFloat32);
    float* kpp = kp.data_ptr<float>();
    float* scp = sc.data_ptr<float>();
    for (int64_t k = 0; k < valid; ++k) {
      const auto i = static_cast<int64_t>(sort_buf_[static_cast<std::size_t>(k)] & 0xffffffffu);
      kpp[2 * k] = static_cast<float>(yx_buf[2 * i + 1]);
      kpp[2 * k + 1] = static_cast<float>(yx_buf[2 * i]);
      scp[k] = sp[i];
    }
    d.keypoints = kp.to(batch.device());
    d.scores = sc.to(batch.device());
    out.push_back(d);
  }
  return out;
}

torch::Tensor XFeat::describe(int b, const torch::Tensor& keypoints) {
  if (!feats_.defined()) throw std::logic_error("XFeat::describe without a detect(..., true)");
  if (keypoints.size(0) == 0) return torch::zeros({0, 64}, feats_.options());
  const auto d = sample(feats_[b].unsqueeze(0), keypoints, in_h_, in_w_, Sampling::Bicubic);
  // [1, 64, N, 1] -> [N, 64]
  return F::normalize(d.view({64, -1}).t().contiguous(), F::NormalizeFuncOptions().dim(1));
}

}  // namespace dlvins::dnn
