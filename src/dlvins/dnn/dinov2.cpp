#include "dlvins/dnn/dinov2.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <torch/torch.h>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/gemm.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/dnn/preprocess.h"

namespace dlvins::dnn {
namespace {

namespace fs = std::filesystem;

// torchvision's Normalize with ImageNet statistics, as AnyLoc and DINOv2's evaluation transforms.
constexpr std::array<float, 3> kMean = {0.485f, 0.456f, 0.406f};
constexpr std::array<float, 3> kStd = {0.229f, 0.224f, 0.225f};
/// DinoVisionTransformer's interpolate_offset of the released backbones (hub/backbones.py).
constexpr double kInterpolateOffset = 0.1;
/// nn.LayerNorm(eps=1e-6), the norm_layer of every DINOv2 ViT.
constexpr double kLayerNormEps = 1e-6;
const std::array<std::string, 4> kFacets = {"query", "key", "value", "token"};

int facetIndex(const std::string& facet) {
  for (std::size_t i = 0; i < kFacets.size(); ++i)
    if (kFacets[i] == facet) return static_cast<int>(i);
  return -1;
}

/// y = LayerNorm(x) row by row (x, y [T, d], distinct); statistics in double.
void layerNorm(const float* x, float* y, int64_t T, int64_t d, const float* w, const float* b) {
  at::parallel_for(0, T, 8, [&](int64_t begin, int64_t end) {
    for (int64_t t = begin; t < end; ++t) {
      const float* xr = x + t * d;
      float* yr = y + t * d;
      double s = 0.0;
      for (int64_t i = 0; i < d; ++i) s += xr[i];
      const double mean = s / static_cast<double>(d);
      double v = 0.0;
      for (int64_t i = 0; i < d; ++i) v += (xr[i] - mean) * (xr[i] - mean);
      const double inv = 1.0 / std::sqrt(v / static_cast<double>(d) + kLayerNormEps);
      for (int64_t i = 0; i < d; ++i) yr[i] = static_cast<float>((xr[i] - mean) * inv) * w[i] + b[i];
    }
  });
}

/// Every row of y [T, n] set to `bias` [n] (a GEMM then accumulates onto it).
void fillRows(float* y, int64_t T, int64_t n, const float* bias) {
  for (int64_t t = 0; t < T; ++t) std::memcpy(y + t * n, bias, sizeof(float) * static_cast<std::size_t>(n));
}
/// Every row of y [T, n] plus `bias` [n].
void addRows(float* y, int64_t T, int64_t n, const float* bias) {
  for (int64_t t = 0; t < T; ++t)
    for (int64_t i = 0; i < n; ++i) y[t * n + i] += bias[i];
}

}  // namespace

Dinov2Options::Dinov2Options() = default;
Dinov2Options::Dinov2Options(const Dinov2Options&) = default;
Dinov2Options::Dinov2Options(Dinov2Options&&) noexcept = default;
Dinov2Options& Dinov2Options::operator=(const Dinov2Options&) = default;
Dinov2Options& Dinov2Options::operator=(Dinov2Options&&) noexcept = default;
Dinov2Options::~Dinov2Options() = default;

void describeOptions(config::OptionScope& s, Dinov2Options& o) {
  s.add("input_width", o.input_width,
        "network input width [px], a multiple of 14; height by aspect ratio, centre-cropped to a multiple of 14; "
        "0 = the image's own size")
      .atLeast(0);
  s.add("layer", o.layer, "block (0-based) whose facet is the dense feature; AnyLoc's ViT-S/14 choice: 10").atLeast(0);
  s.add("facet", o.facet, "facet of that block: query, key, value (of attn.qkv) or token (the block's output)")
      .oneOf({"query", "key", "value", "token"});
  s.add("heads", o.heads, "attention heads, 0 = width / 64 (the released ViTs: ViT-S/14 has 6)").atLeast(0);
  s.add("threads", o.threads,
        "LibTorch intra-op threads of a forward pass, 0 = LibTorch's default (1: the loop closer shares the "
        "cores with the odometry)")
      .atLeast(0);
  s.add("normalize", o.normalize, "L2-normalize each patch feature (AnyLoc's extractor does)");
  s.check("input_width", [&o] {
    return o.input_width % 14 == 0 ? std::string() : std::string("must be a multiple of the patch size 14");
  });
}

std::vector<std::pair<std::string, std::vector<int64_t>>> dinov2ParameterShapes(const Dinov2Config& c) {
  const int64_t d = c.width, h = c.mlp_hidden, p = c.patch;
  std::vector<std::pair<std::string, std::vector<int64_t>>> s = {
      {"cls_token", {1, 1, d}},
      {"pos_embed", {1, 1 + static_cast<int64_t>(c.pos_grid) * c.pos_grid, d}},
      {"mask_token", {1, d}},
      {"patch_embed.proj.weight", {d, 3, p, p}},
      {"patch_embed.proj.bias", {d}}};
  if (c.registers > 0) s.push_back({"register_tokens", {1, c.registers, d}});
  for (int i = 0; i < c.depth; ++i) {
    const std::string b = fmt::format("blocks.{}.", i);
    s.push_back({b + "norm1.weight", {d}});
    s.push_back({b + "norm1.bias", {d}});
    s.push_back({b + "attn.qkv.weight", {3 * d, d}});
    s.push_back({b + "attn.qkv.bias", {3 * d}});
    s.push_back({b + "attn.proj.weight", {d, d}});
    s.push_back({b + "attn.proj.bias", {d}});
    if (c.layer_scale) s.push_back({b + "ls1.gamma", {d}});
    s.push_back({b + "norm2.weight", {d}});
    s.push_back({b + "norm2.bias", {d}});
    s.push_back({b + "mlp.fc1.weight", {h, d}});
    s.push_back({b + "mlp.fc1.bias", {h}});
    s.push_back({b + "mlp.fc2.weight", {d, h}});
    s.push_back({b + "mlp.fc2.bias", {d}});
    if (c.layer_scale) s.push_back({b + "ls2.gamma", {d}});
  }
  s.push_back({"norm.weight", {d}});
  s.push_back({"norm.bias", {d}});
  return s;
}

struct Dinov2::Impl {
  fs::path file;
  Dinov2Options options;
  Dinov2Config config;
  int facet = 2;

  struct Block {
    torch::Tensor norm1_w, norm1_b, qkv_wt, qkv_b, proj_wt, proj_b, norm2_w, norm2_b, fc1_wt, fc1_b, fc2_wt, fc2_b;
  };
  torch::Tensor cls;        // [d]
  torch::Tensor pos;        // [1 + M*M, d]
  torch::Tensor registers;  // [R, d] or undefined
  torch::Tensor patch_wt;   // [3 p p, d]
  torch::Tensor patch_b;    // [d]
  std::vector<Block> blocks;
  torch::Tensor norm_w, norm_b;

  // The positional embedding of the last grid, and the buffers of the last token count.
  int pos_rows = -1, pos_cols = -1;
  torch::Tensor grid_pos;  // [1 + rows*cols, d]
  int64_t tokens = -1;
  torch::Tensor x, h, qkv, scores, probs, ctx, hidden, columns;
  std::vector<float> input;  // [3, H, W] network input of patchFeatures

  const torch::Tensor& positions(int rows, int cols);
  void buffers(int64_t T, int64_t patches);
};

const torch::Tensor& Dinov2::Impl::positions(int rows, int cols) {
  if (rows == pos_rows && cols == pos_cols) return grid_pos;
  const int64_t M = config.pos_grid, d = config.width;
  if (rows == M && cols == M) {
    grid_pos = pos;  // upstream returns pos_embed as is for its own square grid
  } else {
    // interpolate_pos_encoding: bicubic (align_corners=False, no antialias) with the scale factors
    // (n + offset) / M handed to the kernel, the output size floor(M * scale), as F.interpolate
    // does with scale_factor (recompute_scale_factor unset).
    const auto grid = pos.narrow(0, 1, M * M).reshape({1, M, M, d}).permute({0, 3, 1, 2});
    const std::array<double, 2> scales = {(rows + kInterpolateOffset) / static_cast<double>(M),
                                          (cols + kInterpolateOffset) / static_cast<double>(M)};
    const auto up = at::upsample_bicubic2d(grid, c10::nullopt, false, at::ArrayRef<double>(scales));
    if (up.size(2) != rows || up.size(3) != cols)
      throw std::logic_error(fmt::format("positional embedding interpolated to {}x{}, expected {}x{}", up.size(2),
                                         up.size(3), rows, cols));
    grid_pos = torch::cat({pos.narrow(0, 0, 1), up.permute({0, 2, 3, 1}).reshape({rows * cols, d})}, 0).contiguous();
  }
  pos_rows = rows;
  pos_cols = cols;
  return grid_pos;
}

void Dinov2::Impl::buffers(int64_t T, int64_t patches) {
  if (T == tokens) return;
  const int64_t d = config.width, H = config.heads, p = config.patch;
  x = torch::empty({T, d});
  h = torch::empty({T, d});
  qkv = torch::empty({T, 3 * d});
  scores = torch::empty({H, T, T});
  probs = torch::empty({H, T, T});
  ctx = torch::empty({T, d});
  hidden = torch::empty({T, config.mlp_hidden});
  columns = torch::empty({patches, 3 * p * p});
  tokens = T;
}

Dinov2::Dinov2() : impl_(std::make_unique<Impl>()) {}
Dinov2::~Dinov2() = default;

const Dinov2Config& Dinov2::config() const { return impl_->config; }
const Dinov2Options& Dinov2::options() const { return impl_->options; }
const fs::path& Dinov2::file() const { return impl_->file; }

fs::path Dinov2::resolveCheckpoint(const std::string& checkpoint, const std::string& models_dir,
                                   const std::string& option) {
  if (!checkpoint.empty()) {
    const fs::path p(checkpoint);
    std::error_code ec;
    if (fs::exists(p, ec) || p.extension() == ".pth" || p.extension() == ".pt") return p;
  }
  return requireModelFile(modelInfo(checkpoint.empty() ? "dinov2_vits14" : checkpoint), models_dir, option);
}

std::unique_ptr<Dinov2> Dinov2::load(const fs::path& file, const Dinov2Options& options) {
  const StateDict dict = loadCheckpoint(file);
  std::unique_ptr<Dinov2> net(new Dinov2());
  Impl& m = *net->impl_;
  m.file = file;
  m.options = options;
  Dinov2Config& c = m.config;
  const auto fail = [&](const std::string& field, const std::string& why) {
    return InputError(why, {file.string(), 0, field});
  };
  const auto has = [&](const std::string& key) { return dict.count(key) > 0; };

  const auto& pw = requireTensor(dict, "patch_embed.proj.weight", {}, file);
  if (pw.dim() != 4 || pw.size(1) != 3 || pw.size(2) != pw.size(3) || pw.size(2) < 1)
    throw fail("patch_embed.proj.weight",
               fmt::format("shape [{}], expected [width, 3, patch, patch]", fmt::join(pw.sizes().vec(), ", ")));
  c.width = static_cast<int>(pw.size(0));
  c.patch = static_cast<int>(pw.size(2));
  const int64_t d = c.width;
  const auto& pe = requireTensor(dict, "pos_embed", {}, file);
  if (pe.dim() != 3 || pe.size(0) != 1 || pe.size(2) != d || pe.size(1) < 2)
    throw fail("pos_embed", fmt::format("shape [{}], expected [1, 1 + M*M, {}]", fmt::join(pe.sizes().vec(), ", "), d));
  const int64_t n = pe.size(1) - 1;
  const auto M = static_cast<int64_t>(std::llround(std::sqrt(static_cast<double>(n))));
  if (M * M != n) throw fail("pos_embed", fmt::format("{} patch positions are not a square grid", n));
  c.pos_grid = static_cast<int>(M);
  if (has("register_tokens")) {
    const auto& r = dict.at("register_tokens");
    if (r.dim() != 3 || r.size(0) != 1 || r.size(2) != d)
      throw fail("register_tokens",
                 fmt::format("shape [{}], expected [1, R, {}]", fmt::join(r.sizes().vec(), ", "), d));
    c.registers = static_cast<int>(r.size(1));
  }
  c.depth = 0;
  while (has(fmt::format("blocks.{}.norm1.weight", c.depth))) ++c.depth;
  if (c.depth == 0)
    throw fail("blocks.0.norm1.weight", "checkpoint has no transformer block (blocks.N.*, unchunked as released)");
  if (has("blocks.0.mlp.w12.weight"))
    throw fail("blocks.0.mlp.w12.weight", "SwiGLU feed-forward (ViT-g/14) is not supported, only the MLP one");
  const auto& fc1 = requireTensor(dict, "blocks.0.mlp.fc1.weight", {}, file);
  if (fc1.dim() != 2) throw fail("blocks.0.mlp.fc1.weight", "not a matrix");
  c.mlp_hidden = static_cast<int>(fc1.size(0));
  c.layer_scale = has("blocks.0.ls1.gamma");
  if (options.heads > 0)
    c.heads = options.heads;
  else if (d % 64 == 0)
    c.heads = static_cast<int>(d / 64);
  else
    throw fail("heads", fmt::format("width {} is not a multiple of 64: give the number of heads", d));
  if (d % c.heads != 0) throw fail("heads", fmt::format("{} heads do not divide the width {}", c.heads, d));
  if (options.layer < 0 || options.layer >= c.depth)
    throw fail("layer", fmt::format("layer {} outside the checkpoint's blocks 0..{}", options.layer, c.depth - 1));
  m.facet = facetIndex(options.facet);
  if (m.facet < 0) throw fail("facet", fmt::format("unknown facet '{}' (query, key, value, token)", options.facet));
  if (options.input_width < 0 || options.input_width % c.patch != 0)
    throw fail("input_width", fmt::format("{} is not a multiple of the patch size {}", options.input_width, c.patch));

  // Every tensor of the layout, checked by name and shape, converted to float32.
  for (const auto& [key, shape] : dinov2ParameterShapes(c))
    if (key != "mask_token") requireTensor(dict, key, shape, file);
  const auto get = [&](const std::string& key) { return dict.at(key).to(torch::kFloat32).contiguous(); };
  const auto transposed = [&](const std::string& key) { return get(key).t().contiguous(); };
  m.cls = get("cls_token").reshape({d});
  m.pos = get("pos_embed").reshape({1 + n, d});
  if (c.registers > 0) m.registers = get("register_tokens").reshape({c.registers, d});
  m.patch_wt = get("patch_embed.proj.weight").reshape({d, -1}).t().contiguous();
  m.patch_b = get("patch_embed.proj.bias");
  for (int i = 0; i < c.depth; ++i) {
    const std::string b = fmt::format("blocks.{}.", i);
    Impl::Block blk;
    blk.norm1_w = get(b + "norm1.weight");
    blk.norm1_b = get(b + "norm1.bias");
    blk.qkv_wt = transposed(b + "attn.qkv.weight");
    blk.qkv_b = get(b + "attn.qkv.bias");
    // Layer scale folded into the projections that feed the residuals: x + g * (W y + b).
    const auto ls1 = c.layer_scale ? get(b + "ls1.gamma") : torch::ones({d});
    const auto ls2 = c.layer_scale ? get(b + "ls2.gamma") : torch::ones({d});
    blk.proj_wt = (transposed(b + "attn.proj.weight") * ls1.unsqueeze(0)).contiguous();
    blk.proj_b = (get(b + "attn.proj.bias") * ls1).contiguous();
    blk.norm2_w = get(b + "norm2.weight");
    blk.norm2_b = get(b + "norm2.bias");
    blk.fc1_wt = transposed(b + "mlp.fc1.weight");
    blk.fc1_b = get(b + "mlp.fc1.bias");
    blk.fc2_wt = (transposed(b + "mlp.fc2.weight") * ls2.unsqueeze(0)).contiguous();
    blk.fc2_b = (get(b + "mlp.fc2.bias") * ls2).contiguous();
    m.blocks.push_back(std::move(blk));
  }
  m.norm_w = get("norm.weight");
  m.norm_b = get("norm.bias");
  return net;
}

std::pair<int, int> Dinov2::inputSize(int width, int height) const {
  const int p = impl_->config.patch, iw = impl_->options.input_width;
  int w = 0, h = 0;
  if (width > 0 && height > 0) {
    if (iw == 0) {
      w = width / p * p;
      h = height / p * p;
    } else {
      w = iw;
      h = static_cast<int>(static_cast<int64_t>(height) * iw / width) / p * p;
    }
  }
  if (w < p || h < p)
    throw InputError(
        fmt::format("a {}x{} image leaves no {}-px patch row or column at input width {}", width, height, p, iw),
        {impl_->file.string(), 0, "input_width"});
  return {w, h};
}

void Dinov2::patchFeatures(const Image8U& image, std::vector<float>& out, int& rows, int& cols) {
  Impl& m = *impl_;
  if (image.empty() || image.channels != 1)
    throw InputError(fmt::format("DINOv2 takes a non-empty grey image ({} channels given)", image.channels),
                     {m.file.string(), 0, "image"});
  const auto [nw, nh] = inputSize(image.width, image.height);
  c10::InferenceMode guard;
  ScopedThreads threads(m.options.threads);
  // Grey in [0, 1] -> resized (antialiased bicubic, as torchvision's resize of AnyLoc) -> crop.
  auto grey =
      torch::from_blob(const_cast<std::uint8_t*>(image.pixels.data()), {1, 1, image.height, image.width}, torch::kUInt8)
          .to(torch::kFloat32)
          .div_(255.0f);
  int rw = image.width, rh = image.height;
  if (m.options.input_width > 0 && image.width != nw) {
    rw = nw;
    rh = static_cast<int>(static_cast<int64_t>(image.height) * nw / image.width);
    grey = at::_upsample_bicubic2d_aa(grey, {rh, rw}, false);
  }
  // torchvision CenterCrop: top = round((h - crop) / 2), Python's round (half to even).
  const int top = static_cast<int>(std::nearbyint((rh - nh) / 2.0));
  const int left = static_cast<int>(std::nearbyint((rw - nw) / 2.0));
  const auto crop = grey[0][0].narrow(0, top, nh).narrow(1, left, nw).contiguous();
  const float* g = crop.data_ptr<float>();
  const std::size_t plane = static_cast<std::size_t>(nw) * static_cast<std::size_t>(nh);
  m.input.resize(3 * plane);
  for (std::size_t c = 0; c < 3; ++c)
    for (std::size_t i = 0; i < plane; ++i) m.input[c * plane + i] = (g[i] - kMean[c]) / kStd[c];
  Outputs o;
  o.facet = &out;
  forward(m.input.data(), nh, nw, o);
  rows = nh / m.config.patch;
  cols = nw / m.config.patch;
  if (m.options.normalize) {
    const std::size_t d = static_cast<std::size_t>(m.config.width);
    for (std::size_t r = 0; r < out.size() / d; ++r) {
      float* v = out.data() + r * d;
      double s = 0.0;
      for (std::size_t i = 0; i < d; ++i) s += static_cast<double>(v[i]) * v[i];
      const auto inv = static_cast<float>(1.0 / std::max(std::sqrt(s), 1e-12));  // F.normalize's eps
      for (std::size_t i = 0; i < d; ++i) v[i] *= inv;
    }
  }
}

void Dinov2::forward(const float* image, int height, int width, const Outputs& o) {
  Impl& m = *impl_;
  const Dinov2Config& c = m.config;
  const int p = c.patch;
  if (height < p || width < p || height % p != 0 || width % p != 0)
    throw InputError(fmt::format("network input {}x{} is not a multiple of the patch size {}", width, height, p),
                     {m.file.string(), 0, "input_width"});
  c10::InferenceMode guard;
  ScopedThreads threads(m.options.threads);
  const int rows = height / p, cols = width / p;
  const int64_t P = static_cast<int64_t>(rows) * cols, R = c.registers, T = 1 + R + P, d = c.width;
  const int64_t H = c.heads, dh = d / H, K = 3 * p * p, hid = c.mlp_hidden;
  m.buffers(T, P);
  const auto& pos = m.positions(rows, cols);
  if (o.pos_embed) o.pos_embed->assign(pos.data_ptr<float>(), pos.data_ptr<float>() + pos.numel());

  // Patch embedding (the 14x14 stride-14 convolution) as one GEMM over unfolded patches.
  float* col = m.columns.data_ptr<float>();
  for (int py = 0; py < rows; ++py)
    for (int px = 0; px < cols; ++px) {
      float* dst = col + (static_cast<int64_t>(py) * cols + px) * K;
      for (int ch = 0; ch < 3; ++ch)
        for (int ky = 0; ky < p; ++ky) {
          const float* src = image + (static_cast<int64_t>(ch) * height + py * p + ky) * width + px * p;
          std::memcpy(dst + (ch * p + ky) * p, src, sizeof(float) * static_cast<std::size_t>(p));
        }
    }
  float* x = m.x.data_ptr<float>();
  const float* pe = pos.data_ptr<float>();
  // Tokens: [cls + pos_0, registers (no position), patch_i + pos_{1+i}], as prepare_tokens_with_masks.
  for (int64_t i = 0; i < d; ++i) x[i] = m.cls.data_ptr<float>()[i] + pe[i];
  if (R > 0) std::memcpy(x + d, m.registers.data_ptr<float>(), sizeof(float) * static_cast<std::size_t>(R * d));
  float* xp = x + (1 + R) * d;
  fillRows(xp, P, d, m.patch_b.data_ptr<float>());
  sgemm(false, false, P, d, K, 1.0f, col, K, m.patch_wt.data_ptr<float>(), d, 1.0f, xp, d);
  for (int64_t t = 0; t < P; ++t)
    for (int64_t i = 0; i < d; ++i) xp[t * d + i] += pe[(1 + t) * d + i];

  const auto copyRows = [&](const float* src, int64_t stride, std::vector<float>& dst) {
    dst.resize(static_cast<std::size_t>(P * d));
    for (int64_t t = 0; t < P; ++t)
      std::memcpy(dst.data() + t * d, src + (1 + R + t) * stride, sizeof(float) * static_cast<std::size_t>(d));
  };
  const int layer = m.options.layer;
  const int last = o.final_norm ? c.depth - 1 : (o.facet ? layer : -1);
  float* h = m.h.data_ptr<float>();
  float* qkv = m.qkv.data_ptr<float>();
  float* ctx = m.ctx.data_ptr<float>();
  float* hidden = m.hidden.data_ptr<float>();
  float* S = m.scores.data_ptr<float>();
  float* A = m.probs.data_ptr<float>();
  const auto scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(dh)));
  for (int i = 0; i <= last; ++i) {
    const Impl::Block& b = m.blocks[static_cast<std::size_t>(i)];
    layerNorm(x, h, T, d, b.norm1_w.data_ptr<float>(), b.norm1_b.data_ptr<float>());
    fillRows(qkv, T, 3 * d, b.qkv_b.data_ptr<float>());
    sgemm(false, false, T, 3 * d, d, 1.0f, h, d, b.qkv_wt.data_ptr<float>(), 3 * d, 1.0f, qkv, 3 * d);
    if (i == layer && o.facet && m.facet < 3) {
      copyRows(qkv + m.facet * d, 3 * d, *o.facet);
      if (!o.final_norm) break;
    }
    // Attention per head: softmax(q k^T / sqrt(dh)) v, heads shared out over the threads.
    at::parallel_for(0, H, 1, [&](int64_t begin, int64_t end) {
      for (int64_t g = begin; g < end; ++g)
        sgemm(false, true, T, T, dh, scale, qkv + g * dh, 3 * d, qkv + d + g * dh, 3 * d, 0.0f, S + g * T * T, T);
    });
    at::_softmax_out(m.probs, m.scores, -1, false);
    at::parallel_for(0, H, 1, [&](int64_t begin, int64_t end) {
      for (int64_t g = begin; g < end; ++g)
        sgemm(false, false, T, dh, T, 1.0f, A + g * T * T, T, qkv + 2 * d + g * dh, 3 * d, 0.0f, ctx + g * dh, d);
    });
    addRows(x, T, d, b.proj_b.data_ptr<float>());
    sgemm(false, false, T, d, d, 1.0f, ctx, d, b.proj_wt.data_ptr<float>(), d, 1.0f, x, d);
    // Feed-forward: x + ls2 * fc2(gelu(fc1(norm2(x)))).
    layerNorm(x, h, T, d, b.norm2_w.data_ptr<float>(), b.norm2_b.data_ptr<float>());
    fillRows(hidden, T, hid, b.fc1_b.data_ptr<float>());
    sgemm(false, false, T, hid, d, 1.0f, h, d, b.fc1_wt.data_ptr<float>(), hid, 1.0f, hidden, hid);
    at::gelu_(m.hidden);
    addRows(x, T, d, b.fc2_b.data_ptr<float>());
    sgemm(false, false, T, d, hid, 1.0f, hidden, hid, b.fc2_wt.data_ptr<float>(), d, 1.0f, x, d);
    if (i == layer && o.facet && m.facet == 3) copyRows(x, d, *o.facet);
  }
  if (o.final_norm) {
    layerNorm(x, h, T, d, m.norm_w.data_ptr<float>(), m.norm_b.data_ptr<float>());
    copyRows(h, d, *o.final_norm);
  }
}

}  // namespace dlvins::dnn
