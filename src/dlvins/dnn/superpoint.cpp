#include "dlvins/dnn/superpoint.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>

#include <fmt/format.h>
#include <torch/torch.h>

#include "dlvins/core/error.h"

namespace dlvins::dnn {
namespace {

struct ConvSpec {
  const char* name;
  int64_t in, out, kernel;
};

// SuperPointNet's layers in MagicLeap's order: shared encoder, detector head, descriptor head.
constexpr std::array<ConvSpec, 12> kLayers{{{"conv1a", 1, 64, 3},
                                            {"conv1b", 64, 64, 3},
                                            {"conv2a", 64, 64, 3},
                                            {"conv2b", 64, 64, 3},
                                            {"conv3a", 64, 128, 3},
                                            {"conv3b", 128, 128, 3},
                                            {"conv4a", 128, 128, 3},
                                            {"conv4b", 128, 128, 3},
                                            {"convPa", 128, 256, 3},
                                            {"convPb", 256, 65, 1},
                                            {"convDa", 128, 256, 3},
                                            {"convDb", 256, SuperPoint::kDescriptorDim, 1}}};
enum Layer { k1a, k1b, k2a, k2b, k3a, k3b, k4a, k4b, kPa, kPb, kDa, kDb };

void checkImages(const torch::Tensor& images) {
  if (!images.defined() || images.dim() != 4 || images.size(1) != 1 || images.size(0) < 1)
    throw InputError("SuperPoint expects a float batch [B, 1, H, W]", {"", 0, "image"});
  if (!images.is_floating_point())
    throw InputError("SuperPoint expects float pixel values in [0, 1]", {"", 0, "image"});
  const int64_t h = images.size(2), w = images.size(3);
  if (h < SuperPoint::kCell || w < SuperPoint::kCell || h % SuperPoint::kCell != 0 || w % SuperPoint::kCell != 0)
    throw InputError(fmt::format("SuperPoint needs H and W positive multiples of 8, got {}x{} (letterbox first)", w, h),
                     {"", 0, "image"});
}

}  // namespace

SuperPoint::SuperPoint(const StateDict& weights, const std::filesystem::path& checkpoint, SuperPointOptions options,
                       torch::Device device)
    : options_(options), device_(device) {
  if (options_.nms_radius < 0 || options_.remove_borders < 0)
    throw InputError("SuperPoint nms_radius and remove_borders must be >= 0", {"", 0, "superpoint"});
  torch::NoGradGuard no_grad;
  mkldnn_ = device_.is_cpu() && at::hasMKLDNN();
#if defined(__x86_64__) && defined(__GNUC__)
  bf16_ = options_.bfloat16 && mkldnn_ && __builtin_cpu_supports("avx512bf16");
#endif
  // fp32 on CPU: the whole network as one oneDNN graph (fused ReLU, Winograd 3x3 layers, buffers
  // reused across frames); ATen's oneDNN path (weights packed below) only otherwise.
  const bool graph = device_.is_cpu() && !bf16_ && oneDnnConvNetAvailable();
  convs_.reserve(kLayers.size());
  for (const auto& l : kLayers) {
    const std::string name = l.name;
    Conv c;
    c.weight = requireTensor(weights, name + ".weight", {l.out, l.in, l.kernel, l.kernel}, checkpoint)
                   .to(device_, torch::kFloat)
                   .contiguous();
    c.bias = requireTensor(weights, name + ".bias", {l.out}, checkpoint).to(device_, torch::kFloat).contiguous();
    c.padding = l.kernel / 2;
    // Reordering once into oneDNN's blocked layout saves a weight reorder per layer and frame; the
    // whole encoder then stays in oneDNN tensors (no NCHW <-> blocked reorders between layers).
    if (mkldnn_ && !graph) {
      const auto type = bf16_ ? torch::kBFloat16 : torch::kFloat;
      c.packed = at::mkldnn_reorder_conv2d_weight(c.weight.to_mkldnn(type), {c.padding, c.padding}, {1, 1}, {1, 1}, 1);
      c.packed_bias = c.bias.to(type);
    }
    convs_.push_back(std::move(c));
  }
  // ReLU before the 2x2 max-pool equals ReLU after it (both monotone).
  if (graph) {
    std::vector<ConvNetLayer> layers;
    for (std::size_t i = 0; i < kLayers.size(); ++i) {
      ConvNetLayer l;
      l.weight = convs_[i].weight;
      l.bias = convs_[i].bias;
      l.input = i == kPa || i == kDa ? static_cast<int>(k4b) : static_cast<int>(i) - 1;  // -1 for conv1a: the image
      l.relu = i != kPb && i != kDb;
      l.pool2 = i == k1b || i == k2b || i == k3b;
      l.winograd = options_.winograd && kLayers[i].kernel == 3 && kLayers[i].in >= 64;
      layers.push_back(std::move(l));
    }
    net_ = std::make_unique<OneDnnConvNet>(std::move(layers));
  }
}

std::string SuperPoint::implementation(int layer) const { return net_ ? net_->implementation(layer) : "libtorch"; }

int64_t SuperPoint::parameterCount() const {
  int64_t n = 0;
  for (const auto& c : convs_) n += c.weight.numel() + c.bias.numel();
  return n;
}

torch::Tensor SuperPoint::conv(const Conv& c, const torch::Tensor& x, bool relu) const {
  torch::Tensor y =
      mkldnn_ ? torch::mkldnn_convolution(x, c.packed, c.packed_bias, {c.padding, c.padding}, {1, 1}, {1, 1}, 1)
              : torch::conv2d(x, c.weight, c.bias, 1, c.padding);
  return relu ? y.relu_() : y;
}

SuperPointRaw SuperPoint::forwardRaw(const torch::Tensor& images, bool descriptors) {
  checkImages(images);
  c10::InferenceMode guard;
  if (net_) {
    auto out = net_->run(images, descriptors ? std::vector<int>{kPb, kDb} : std::vector<int>{kPb});
    SuperPointRaw raw;
    raw.logits = std::move(out[0]);
    if (descriptors) raw.descriptors = std::move(out[1]);
    return raw;
  }
  torch::Tensor x = images.to(device_, torch::kFloat).contiguous();
  if (mkldnn_) x = x.to_mkldnn(bf16_ ? torch::kBFloat16 : torch::kFloat);
  const auto& L = convs_;
  // ReLU commutes with the 2x2 max-pool (both monotone), so it runs on the pooled map: a quarter of
  // the pixels (exactly the same values).
  x = conv(L[k1a], x, true);
  x = torch::max_pool2d(conv(L[k1b], x, false), 2, 2).relu_();
  x = conv(L[k2a], x, true);
  x = torch::max_pool2d(conv(L[k2b], x, false), 2, 2).relu_();
  x = conv(L[k3a], x, true);
  x = torch::max_pool2d(conv(L[k3b], x, false), 2, 2).relu_();
  x = conv(L[k4a], x, true);
  x = conv(L[k4b], x, true);
  SuperPointRaw raw;
  raw.logits = conv(L[kPb], conv(L[kPa], x, true), false);
  if (mkldnn_) raw.logits = raw.logits.to_dense().to(torch::kFloat);
  if (descriptors) {
    raw.descriptors = conv(L[kDb], conv(L[kDa], x, true), false);
    if (mkldnn_) raw.descriptors = raw.descriptors.to_dense().to(torch::kFloat);
  }
  return raw;
}

std::vector<SuperPointFeatures> SuperPoint::forward(const torch::Tensor& images, int max_keypoints, bool descriptors,
                                                    const std::vector<torch::Tensor>& masks) {
  checkImages(images);
  const int64_t batch = images.size(0), h = images.size(2), w = images.size(3);
  if (!masks.empty() && static_cast<int64_t>(masks.size()) != batch)
    throw InputError(fmt::format("{} masks for {} images", masks.size(), batch), {"", 0, "mask"});
  for (const auto& m : masks)
    if (m.defined() && (m.dim() != 2 || m.size(0) != h || m.size(1) != w))
      throw InputError(fmt::format("mask must be [{}, {}] like the image tensor", h, w), {"", 0, "mask"});

  const SuperPointRaw raw = forwardRaw(images, descriptors);
  c10::InferenceMode guard;
  const torch::Tensor heat = superPointHeatmap(raw.logits).to(torch::kCPU).contiguous();
  std::vector<SuperPointFeatures> out;
  out.reserve(static_cast<std::size_t>(batch));
  for (int64_t b = 0; b < batch; ++b) {
    const torch::Tensor mask = masks.empty() ? torch::Tensor() : masks[static_cast<std::size_t>(b)];
    SuperPointFeatures f = selectSuperPointKeypoints(heat[b], options_, max_keypoints, mask, &suppressed_);
    if (descriptors)
      f.descriptors = sampleSuperPointDescriptors(raw.descriptors[b], f.keypoints);
    else
      f.descriptors = torch::empty({f.keypoints.size(0), 0}, torch::kFloat);
    out.push_back(std::move(f));
  }
  return out;
}

torch::Tensor superPointHeatmap(const torch::Tensor& logits) {
  if (!logits.defined() || logits.dim() != 4 || logits.size(1) != 65)
    throw InputError("SuperPoint detector logits must be [B, 65, Hc, Wc]", {"", 0, "logits"});
  const torch::Tensor l = logits.to(torch::kCPU, torch::kFloat).contiguous();
  const int64_t batch = l.size(0), hc = l.size(2), wc = l.size(3), cell = SuperPoint::kCell, w = wc * cell;
  torch::Tensor heat = torch::empty({batch, hc * cell, w}, torch::kFloat);
  // Softmax over the 65 channels (stable: exp(l - max) / sum), dustbin dropped, and channel c of cell
  // (i, j) written to pixel (8i + c / 8, 8j + c % 8): the official reshape/transpose. A sequential
  // loop over one row of cells at a time (the 65 x Wc exponentials stay in cache), no parallel region.
  const float* src = l.data_ptr<float>();
  float* dst = heat.data_ptr<float>();
  const int64_t plane = hc * wc;
  std::vector<float> e(static_cast<std::size_t>(65 * wc)), mx(static_cast<std::size_t>(wc)), inv(mx.size());
  for (int64_t b = 0; b < batch; ++b)
    for (int64_t i = 0; i < hc; ++i) {
      const float* row = src + b * 65 * plane + i * wc;
      std::copy_n(row, wc, mx.begin());
      for (int64_t ch = 1; ch < 65; ++ch)
        for (int64_t j = 0; j < wc; ++j) mx[j] = std::max(mx[j], row[ch * plane + j]);
      std::fill(inv.begin(), inv.end(), 0.0f);
      for (int64_t ch = 0; ch < 65; ++ch)
        for (int64_t j = 0; j < wc; ++j) {
          const float v = std::exp(row[ch * plane + j] - mx[j]);
          e[ch * wc + j] = v;
          inv[j] += v;
        }
      for (auto& v : inv) v = 1.0f / v;
      float* out = dst + (b * hc + i) * cell * w;
      for (int64_t ch = 0; ch < 64; ++ch) {
        float* line = out + (ch / cell) * w + ch % cell;
        for (int64_t j = 0; j < wc; ++j) line[j * cell] = e[ch * wc + j] * inv[j];
      }
    }
  return heat;
}

SuperPointFeatures selectSuperPointKeypoints(const torch::Tensor& heatmap, const SuperPointOptions& options,
                                             int max_keypoints, const torch::Tensor& mask,
                                             std::vector<uint8_t>* scratch) {
  if (!heatmap.defined() || heatmap.dim() != 2) throw InputError("heatmap must be [H, W]", {"", 0, "heatmap"});
  const torch::Tensor heat = heatmap.to(torch::kCPU, torch::kFloat).contiguous();
  const int64_t h = heat.size(0), w = heat.size(1);
  torch::Tensor allowed;
  if (mask.defined()) {
    if (mask.dim() != 2 || mask.size(0) != h || mask.size(1) != w)
      throw InputError("mask must have the heatmap's size", {"", 0, "mask"});
    allowed = mask.to(torch::kCPU).ne(0).to(torch::kUInt8).contiguous();
  }
  const float* s = heat.data_ptr<float>();
  const uint8_t* m = allowed.defined() ? allowed.data_ptr<uint8_t>() : nullptr;
  const float threshold = options.detection_threshold;

  using Candidate = std::pair<float, int64_t>;  // (score, raster index)
  std::vector<Candidate> cand;
  for (int64_t i = 0; i < h * w; ++i)
    if (s[i] >= threshold && (m == nullptr || m[i] != 0)) cand.emplace_back(s[i], i);
  // Best first; equal scores in raster order so that the result is deterministic.
  const auto worse = [](const Candidate& a, const Candidate& b) {
    return a.first < b.first || (a.first == b.first && a.second > b.second);
  };
  std::make_heap(cand.begin(), cand.end(), worse);

  std::vector<uint8_t> local;
  std::vector<uint8_t>& suppressed = scratch != nullptr ? *scratch : local;
  suppressed.assign(static_cast<std::size_t>(h * w), 0);
  const int64_t r = options.nms_radius, border = options.remove_borders;
  std::vector<float> xy, score;
  // Greedy NMS in score order is exact and prefix-stable: a point's fate depends only on better points,
  // so stopping once `max_keypoints` interior points are kept equals NMS + border removal + top-k.
  for (auto end = cand.end(); end != cand.begin();) {
    std::pop_heap(cand.begin(), end, worse);
    --end;
    const auto [value, idx] = *end;
    if (suppressed[static_cast<std::size_t>(idx)] != 0) continue;
    const int64_t y = idx / w, x = idx % w;
    for (int64_t yy = std::max<int64_t>(0, y - r); yy <= std::min(h - 1, y + r); ++yy)
      std::fill_n(suppressed.begin() + yy * w + std::max<int64_t>(0, x - r),
                  std::min(w - 1, x + r) - std::max<int64_t>(0, x - r) + 1, uint8_t{1});
    if (x < border || x >= w - border || y < border || y >= h - border) continue;
    xy.push_back(static_cast<float>(x));
    xy.push_back(static_cast<float>(y));
    score.push_back(value);
    if (max_keypoints > 0 && static_cast<int64_t>(score.size()) >= max_keypoints) break;
  }
  const auto n = static_cast<int64_t>(score.size());
  SuperPointFeatures f;
  f.keypoints = torch::from_blob(xy.data(), {n, 2}, torch::kFloat).clone();
  f.scores = torch::from_blob(score.data(), {n}, torch::kFloat).clone();
  return f;
}

torch::Tensor sampleSuperPointDescriptors(const torch::Tensor& coarse, const torch::Tensor& keypoints, int64_t cell) {
  if (!coarse.defined() || coarse.dim() != 3)
    throw InputError("coarse descriptors must be [C, Hc, Wc]", {"", 0, "descriptors"});
  if (!keypoints.defined() || keypoints.dim() != 2 || keypoints.size(1) != 2)
    throw InputError("keypoints must be [N, 2]", {"", 0, "keypoints"});
  const int64_t c = coarse.size(0), hc = coarse.size(1), wc = coarse.size(2), n = keypoints.size(0);
  // A plain loop over the <= 4 cells each keypoint touches: it normalises only those cells (not the
  // whole map) and runs no parallel region (small ops on a loaded 2-core machine wait for time slices).
  const torch::Tensor map = coarse.to(torch::kCPU, torch::kFloat).contiguous();
  const torch::Tensor kp = keypoints.to(torch::kCPU, torch::kFloat).contiguous();
  torch::Tensor out = torch::zeros({n, c}, torch::kFloat);
  const float* m = map.data_ptr<float>();
  const float* k = kp.data_ptr<float>();
  float* o = out.data_ptr<float>();
  const auto s = static_cast<double>(cell);
  // grid_sample with align_corners = true maps the normalised [-1, 1] onto cell centres 0 .. Wc-1, so
  // LightGlue's x' = (x - (s/2 - 0.5)) / (Wc s - s/2 - 0.5) * 2 - 1 is the cell coordinate below.
  const double fx = static_cast<double>(wc - 1) / (static_cast<double>(wc) * s - s / 2 - 0.5);
  const double fy = static_cast<double>(hc - 1) / (static_cast<double>(hc) * s - s / 2 - 0.5);
  const int64_t plane = hc * wc;
  for (int64_t i = 0; i < n; ++i) {
    const double u = (k[2 * i] - (s / 2 - 0.5)) * fx, v = (k[2 * i + 1] - (s / 2 - 0.5)) * fy;
    const double x0 = std::floor(u), y0 = std::floor(v), ax = u - x0, ay = v - y0;
    float* row = o + i * c;
    for (int corner = 0; corner < 4; ++corner) {
      const int64_t xi = static_cast<int64_t>(x0) + (corner & 1), yi = static_cast<int64_t>(y0) + (corner >> 1);
      const double weight = ((corner & 1) ? ax : 1 - ax) * ((corner >> 1) ? ay : 1 - ay);
      if (xi < 0 || yi < 0 || xi >= wc || yi >= hc || weight == 0) continue;  // zero padding
      const float* src = m + yi * wc + xi;
      double norm2 = 0;
      for (int64_t ch = 0; ch < c; ++ch) norm2 += static_cast<double>(src[ch * plane]) * src[ch * plane];
      const auto wn = static_cast<float>(weight / std::max(std::sqrt(norm2), 1e-12));
      for (int64_t ch = 0; ch < c; ++ch) row[ch] += wn * src[ch * plane];
    }
    double norm2 = 0;
    for (int64_t ch = 0; ch < c; ++ch) norm2 += static_cast<double>(row[ch]) * row[ch];
    const auto inv = static_cast<float>(1.0 / std::max(std::sqrt(norm2), 1e-12));
    for (int64_t ch = 0; ch < c; ++ch) row[ch] *= inv;
  }
  return out;
}

}  // namespace dlvins::dnn
