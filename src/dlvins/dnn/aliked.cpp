#include "dlvins/dnn/aliked.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <ATen/Parallel.h>

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "dlvins/core/error.h"

namespace dlvins::dnn {

namespace {

const std::array<AlikedConfig, 4>& configs() {
  static const std::array<AlikedConfig, 4> cfgs = {{
      {"aliked-t16", 8, 16, 32, 64, 64, 3, 16},
      {"aliked-n16", 16, 32, 64, 128, 128, 3, 16},
      {"aliked-n16rot", 16, 32, 64, 128, 128, 3, 16},
      {"aliked-n32", 16, 32, 64, 128, 128, 3, 32},
  }};
  return cfgs;
}

void addBn(std::vector<TensorSpec>& s, const std::string& key, int64_t c) {
  for (const char* n : {".weight", ".bias", ".running_mean", ".running_var"}) s.push_back({key + n, {c}});
}

torch::Tensor normalizeRows(const torch::Tensor& x) {
  return x / x.norm(2, {1}, true).clamp_min(1e-12);  // F.normalize(p=2, dim=1)
}

// SELU on a temporary, in place (no new full-resolution buffer).
torch::Tensor seluInPlace(torch::Tensor x) {
  seluInPlaceFast(x);
  return x;
}

ImageRegion wholeIfEmpty(const ImageRegion& r, int64_t h, int64_t w) {
  if (r.width > 0 && r.height > 0) return r;
  return {0, 0, static_cast<int>(w), static_cast<int>(h)};
}

}  // namespace

const AlikedConfig& alikedConfig(const std::string& name) {
  for (const auto& c : configs())
    if (c.name == name) return c;
  throw InputError(
      fmt::format("unknown ALIKED model '{}' (known: aliked-t16, aliked-n16, aliked-n16rot, aliked-n32)", name),
      {"", 0, "model"});
}

std::vector<std::string> alikedModelNames() {
  std::vector<std::string> n;
  for (const auto& c : configs()) n.push_back(c.name);
  return n;
}

std::vector<TensorSpec> alikedTensorSpecs(const AlikedConfig& c) {
  std::vector<TensorSpec> s;
  s.push_back({"block1.conv1.weight", {c.c1, 3, 3, 3}});
  addBn(s, "block1.bn1", c.c1);
  s.push_back({"block1.conv2.weight", {c.c1, c.c1, 3, 3}});
  addBn(s, "block1.bn2", c.c1);
  s.push_back({"block2.conv1.weight", {c.c2, c.c1, 3, 3}});
  addBn(s, "block2.bn1", c.c2);
  s.push_back({"block2.conv2.weight", {c.c2, c.c2, 3, 3}});
  addBn(s, "block2.bn2", c.c2);
  s.push_back({"block2.downsample.weight", {c.c2, c.c1, 1, 1}});
  s.push_back({"block2.downsample.bias", {c.c2}});
  const auto dcnBlock = [&](const std::string& b, int64_t in, int64_t out) {
    s.push_back({b + ".conv1.offset_conv.weight", {18, in, 3, 3}});
    s.push_back({b + ".conv1.offset_conv.bias", {18}});
    s.push_back({b + ".conv1.regular_conv.weight", {out, in, 3, 3}});
    addBn(s, b + ".bn1", out);
    s.push_back({b + ".conv2.offset_conv.weight", {18, out, 3, 3}});
    s.push_back({b + ".conv2.offset_conv.bias", {18}});
    s.push_back({b + ".conv2.regular_conv.weight", {out, out, 3, 3}});
    addBn(s, b + ".bn2", out);
    s.push_back({b + ".downsample.weight", {out, in, 1, 1}});
    s.push_back({b + ".downsample.bias", {out}});
  };
  dcnBlock("block3", c.c2, c.c3);
  dcnBlock("block4", c.c3, c.c4);
  const int64_t q = c.dim / 4;
  s.push_back({"conv1.weight", {q, c.c1, 1, 1}});
  s.push_back({"conv2.weight", {q, c.c2, 1, 1}});
  s.push_back({"conv3.weight", {q, c.c3, 1, 1}});
  s.push_back({"conv4.weight", {q, c.dim, 1, 1}});
  s.push_back({"score_head.0.weight", {8, c.dim, 1, 1}});
  s.push_back({"score_head.2.weight", {4, 8, 3, 3}});
  s.push_back({"score_head.4.weight", {4, 4, 3, 3}});
  s.push_back({"score_head.6.weight", {1, 4, 3, 3}});
  s.push_back({"desc_head.offset_conv.0.weight", {2 * c.M, c.dim, c.K, c.K}});
  s.push_back({"desc_head.offset_conv.0.bias", {2 * c.M}});
  s.push_back({"desc_head.offset_conv.2.weight", {2 * c.M, 2 * c.M, 1, 1}});
  s.push_back({"desc_head.offset_conv.2.bias", {2 * c.M}});
  s.push_back({"desc_head.sf_conv.weight", {c.dim, c.dim, 1, 1}});
  s.push_back({"desc_head.agg_weights", {c.M, c.dim, c.dim}});
  return s;
}

Aliked::Aliked(const std::string& model_name, const StateDict& dict, const std::filesystem::path& file,
               const std::string& prefix)
    : cfg_(alikedConfig(model_name)) {
  c10::InferenceMode guard;
  const TensorReader r(dict, file, prefix);
  const auto& c = cfg_;
  b1c1_ = r.conv("block1.conv1", c.c1, 3, 3, false, "block1.bn1", 1);
  b1c2_ = r.conv("block1.conv2", c.c1, c.c1, 3, false, "block1.bn2", 1);
  b2c1_ = r.conv("block2.conv1", c.c2, c.c1, 3, false, "block2.bn1", 1);
  b2c2_ = r.conv("block2.conv2", c.c2, c.c2, 3, false, "block2.bn2", 1);
  b2down_ = r.conv("block2.downsample", c.c2, c.c1, 1, true, "", 0);
  const auto dcn = [&](const std::string& key, int64_t out, int64_t in, const std::string& bn) {
    DeformUnit d;
    d.offset = r.conv(key + ".offset_conv", 18, in, 3, true, "", 1);
    d.main = r.conv(key + ".regular_conv", out, in, 3, false, bn, 1);
    d.prepare();
    return d;
  };
  b3c1_ = dcn("block3.conv1", c.c3, c.c2, "block3.bn1");
  b3c2_ = dcn("block3.conv2", c.c3, c.c3, "block3.bn2");
  b3down_ = r.conv("block3.downsample", c.c3, c.c2, 1, true, "", 0);
  b4c1_ = dcn("block4.conv1", c.c4, c.c3, "block4.bn1");
  b4c2_ = dcn("block4.conv2", c.c4, c.c4, "block4.bn2");
  b4down_ = r.conv("block4.downsample", c.c4, c.c3, 1, true, "", 0);
  const int64_t q = c.dim / 4;
  agg1_ = r.conv("conv1", q, c.c1, 1, false, "", 0);
  agg2_ = r.conv("conv2", q, c.c2, 1, false, "", 0);
  agg3_ = r.conv("conv3", q, c.c3, 1, false, "", 0);
  agg4_ = r.conv("conv4", q, c.dim, 1, false, "", 0);
  score0_ = r.get("score_head.0.weight", {8, c.dim, 1, 1});
  for (int64_t i = 0; i < 4; ++i)
    score0_parts_.push_back({score0_.narrow(1, i * q, q).contiguous(), torch::zeros({8}), 0});
  score1_ = r.conv("score_head.2", 4, 8, 3, false, "", 1);
  score2_ = r.conv("score_head.4", 4, 4, 3, false, "", 1);
  score3_ = r.conv("score_head.6", 1, 4, 3, false, "", 1);
  const int64_t m2 = 2 * c.M;
  off0_conv_w_ = r.get("desc_head.offset_conv.0.weight", {m2, c.dim, c.K, c.K});
  off0_w_ = off0_conv_w_.permute({0, 2, 3, 1}).reshape({m2, c.K * c.K * c.dim}).contiguous();
  off0_b_ = r.get("desc_head.offset_conv.0.bias", {m2});
  off1_w_ = r.get("desc_head.offset_conv.2.weight", {m2, m2, 1, 1}).view({m2, m2});
  off1_b_ = r.get("desc_head.offset_conv.2.bias", {m2});
  sf_w_ = r.get("desc_head.sf_conv.weight", {c.dim, c.dim, 1, 1}).view({c.dim, c.dim});
  agg_w_ = r.get("desc_head.agg_weights", {c.M, c.dim, c.dim}).reshape({c.M * c.dim, c.dim});
}

void Aliked::to(const torch::Device& device) {
  for (auto* c : {&b1c1_, &b1c2_, &b2c1_, &b2c2_, &b2down_, &b3down_, &b4down_, &agg1_, &agg2_, &agg3_, &agg4_,
                  &score1_, &score2_, &score3_})
    c->to(device);
  for (auto* d : {&b3c1_, &b3c2_, &b4c1_, &b4c2_}) d->to(device);
  for (auto& c : score0_parts_) c.to(device);
  score0_ = score0_.to(device);  // denseScoreMap, the reference path
}

AlikedDense Aliked::onCpu(const AlikedDense& dense, bool features) {
  AlikedDense d = dense;
  const auto cpu = [](const torch::Tensor& t) { return t.defined() ? t.to(torch::kCPU) : t; };
  d.score = cpu(dense.score);
  if (features) {
    d.x1 = cpu(dense.x1);
    d.x2 = cpu(dense.x2);
    d.x3 = cpu(dense.x3);
    d.x4 = cpu(dense.x4);
  } else {
    d.x1 = d.x2 = d.x3 = d.x4 = torch::Tensor();
  }
  return d;
}

AlikedDense Aliked::encode(const torch::Tensor& batch, StageTimes* times) const {
  if (batch.dim() != 4 || batch.size(1) != 3 || batch.size(2) % kGridMultiple != 0 ||
      batch.size(3) % kGridMultiple != 0)
    throw InputError(fmt::format("ALIKED needs a [B, 3, H, W] batch with H, W multiples of 32, got {}",
                                 fmt::format("{}", fmt::join(batch.sizes().vec(), "x"))),
                     {"", 0, "input"});
  StageClock clock(times);
  // Channels-last throughout: oneDNN's convolutions, pooling and the deformable im2col are
  // fastest on pixel-major data.
  const auto x = batch.to(torch::kFloat32).contiguous(at::MemoryFormat::ChannelsLast);
  clock.mark("input");
  // Encoder.
  auto x1 = seluInPlace(applyConv(seluInPlace(applyConv(x, b1c1_)), b1c2_));
  clock.mark("block1");
  auto x2in = at::avg_pool2d(x1, {2, 2}, {2, 2});
  auto x2 = applyConv(seluInPlace(applyConv(x2in, b2c1_)), b2c2_);
  x2 = seluInPlace(x2.add_(applyConv(x2in, b2down_)));
  clock.mark("block2");
  auto x3in = at::avg_pool2d(x2, {4, 4}, {4, 4});
  auto x3 = b3c2_.forward(seluInPlace(b3c1_.forward(x3in, times)), times);
  x3 = seluInPlace(x3.add_(applyConv(x3in, b3down_)));
  clock.mark("block3");
  auto x4in = at::avg_pool2d(x3, {4, 4}, {4, 4});
  auto x4 = b4c2_.forward(seluInPlace(b4c1_.forward(x4in, times)), times);
  x4 = seluInPlace(x4.add_(applyConv(x4in, b4down_)));
  clock.mark("block4");
  // Aggregation (kept per scale).
  AlikedDense d;
  d.height = x.size(2);
  d.width = x.size(3);
  d.x1 = seluInPlace(applyConv(x1, agg1_));
  clock.mark("agg1");
  d.x2 = seluInPlace(applyConv(x2, agg2_));
  d.x3 = seluInPlace(applyConv(x3, agg3_));
  d.x4 = seluInPlace(applyConv(x4, agg4_));
  clock.mark("agg2-4");
  // Score head: its first 1x1 conv distributes over the concatenation and commutes with the
  // bilinear upsampling, so it runs at each scale's own resolution on 8 channels.
  auto s = applyConv(d.x1, score0_parts_[0]);
  clock.mark("score0 x1");
  addUpsampled(
      s, {applyConv(d.x2, score0_parts_[1]), applyConv(d.x3, score0_parts_[2]), applyConv(d.x4, score0_parts_[3])});
  clock.mark("score0 up+add");
  d.score = smallConvStack(s, {&score1_, &score2_, &score3_});  // = scoreHeadTail(s), planar loops
  clock.mark("score tail");
  return d;
}

torch::Tensor Aliked::scoreHeadTail(torch::Tensor s) const {
  // The reference path (denseScoreMap): ATen's SELU and oneDNN's convolutions.
  s = at::selu(s);
  s = at::selu(applyConv(s, score1_));
  s = at::selu(applyConv(s, score2_));
  return at::sigmoid(applyConv(s, score3_));
}

torch::Tensor Aliked::denseFeatureMap(const AlikedDense& d) const {
  const std::vector<int64_t> size = {d.height, d.width};
  const auto cat = at::cat({d.x1, at::upsample_bilinear2d(d.x2, size, true), at::upsample_bilinear2d(d.x3, size, true),
                            at::upsample_bilinear2d(d.x4, size, true)},
                           1);
  return cat / cat.norm(2, {1}, true).clamp_min(1e-12);
}

torch::Tensor Aliked::denseScoreMap(const AlikedDense& d) const {
  const std::vector<int64_t> size = {d.height, d.width};
  const auto cat = at::cat({d.x1, at::upsample_bilinear2d(d.x2, size, true), at::upsample_bilinear2d(d.x3, size, true),
                            at::upsample_bilinear2d(d.x4, size, true)},
                           1);
  return scoreHeadTail(at::conv2d(cat, score0_));
}

torch::Tensor Aliked::pixelFeatures(const AlikedDense& d, int64_t b, const torch::Tensor& xy,
                                    const ImageRegion& region_in) const {
  const auto region = wholeIfEmpty(region_in, d.height, d.width);
  const auto x = xy.select(1, 0), y = xy.select(1, 1);
  const auto inside =
      (x >= region.x0) & (x < region.x0 + region.width) & (y >= region.y0) & (y < region.y0 + region.height);
  auto f = normalizeRows(pyramidFeatures(d.x1[b], {d.x2[b], d.x3[b], d.x4[b]}, xy));
  return f * inside.unsqueeze(1).to(f.scalar_type());
}

torch::Tensor Aliked::sampleFeatures(const AlikedDense& d, int64_t b, const torch::Tensor& xy_in,
                                     const ImageRegion& region_in) const {
  const auto region = wholeIfEmpty(region_in, d.height, d.width);
  const int64_t q = cfg_.dim / 4, dim = cfg_.dim, H = d.height, W = d.width, P = xy_in.size(0);
  const auto xy = xy_in.to(torch::kFloat32).contiguous();
  const auto x1 = d.x1[b].permute({1, 2, 0}).contiguous();  // [H, W, q] (a view when channels-last)
  struct Level {
    torch::Tensor map;  // [h, w, q]
    int64_t h, w;
    float sx, sy;
  };
  std::vector<Level> levels;
  for (const auto* m : {&d.x2, &d.x3, &d.x4}) {
    const auto t = (*m)[b].permute({1, 2, 0}).contiguous();
    const int64_t h = t.size(0), w = t.size(1);
    levels.push_back({t, h, w, static_cast<float>(w - 1) / static_cast<float>(W - 1),
                      static_cast<float>(h - 1) / static_cast<float>(H - 1)});
  }
  auto out = torch::zeros({P, dim});
  const float* pp = xy.data_ptr<float>();
  const float* x1p = x1.data_ptr<float>();
  float* op = out.data_ptr<float>();
  const int64_t rx0 = region.x0, ry0 = region.y0, rx1 = region.x0 + region.width, ry1 = region.y0 + region.height;
  at::parallel_for(0, P, 64, [&](int64_t begin, int64_t end) {
    std::vector<float> f(static_cast<std::size_t>(dim));
    for (int64_t i = begin; i < end; ++i) {
      const float px = pp[2 * i], py = pp[2 * i + 1];
      const float fx = std::floor(px), fy = std::floor(py);
      const auto xl = static_cast<int64_t>(fx), yl = static_cast<int64_t>(fy);
      const float lx = px - fx, ly = py - fy;
      float* o = op + i * dim;
      for (int corner = 0; corner < 4; ++corner) {
        const int64_t cx = xl + (corner & 1), cy = yl + (corner >> 1);
        const float wgt = ((corner & 1) ? lx : 1 - lx) * ((corner >> 1) ? ly : 1 - ly);
        if (wgt == 0.f || cx < rx0 || cx >= rx1 || cy < ry0 || cy >= ry1) continue;
        // The concatenated feature at pixel (cx, cy), then its L2 normalisation.
        std::copy(x1p + (cy * W + cx) * q, x1p + (cy * W + cx) * q + q, f.begin());
        for (std::size_t l = 0; l < levels.size(); ++l) {
          const auto& L = levels[l];
          const float sx = static_cast<float>(cx) * L.sx, sy = static_cast<float>(cy) * L.sy;
          const auto ax = static_cast<int64_t>(std::floor(sx)), ay = static_cast<int64_t>(std::floor(sy));
          const float bx = sx - static_cast<float>(ax), by = sy - static_cast<float>(ay);
          const int64_t ax1 = std::min(ax + 1, L.w - 1), ay1 = std::min(ay + 1, L.h - 1);
          const float* m = L.map.data_ptr<float>();
          const float* v00 = m + (ay * L.w + ax) * q;
          const float* v01 = m + (ay * L.w + ax1) * q;
          const float* v10 = m + (ay1 * L.w + ax) * q;
          const float* v11 = m + (ay1 * L.w + ax1) * q;
          const float w00 = (1 - bx) * (1 - by), w01 = bx * (1 - by), w10 = (1 - bx) * by, w11 = bx * by;
          float* dst = f.data() + (l + 1) * q;
          for (int64_t c = 0; c < q; ++c) dst[c] = w00 * v00[c] + w01 * v01[c] + w10 * v10[c] + w11 * v11[c];
        }
        float n2 = 0;
        for (int64_t c = 0; c < dim; ++c) n2 += f[static_cast<std::size_t>(c)] * f[static_cast<std::size_t>(c)];
        const float s = wgt / std::max(std::sqrt(n2), 1e-12f);
        for (int64_t c = 0; c < dim; ++c) o[c] += s * f[static_cast<std::size_t>(c)];
      }
    }
  });
  return out;
}

torch::Tensor Aliked::sddh(const torch::Tensor& patches, const torch::Tensor& kpts_rel,
                           const std::function<torch::Tensor(const torch::Tensor&)>& features_at,
                           double max_offset) const {
  const int64_t n = kpts_rel.size(0), m = cfg_.M, c = cfg_.dim;
  auto off = at::addmm(off0_b_, patches, off0_w_.t());
  off = at::addmm(off1_b_, at::selu(off), off1_w_.t()).clamp_(-max_offset, max_offset);  // [N, 2M]
  const auto offset = at::stack({off.narrow(1, 0, m), off.narrow(1, m, m)}, 2);          // [N, M, 2]
  const auto pos = kpts_rel.unsqueeze(1) + offset;
  const auto feats = features_at(pos.reshape({n * m, 2}));  // [N*M, C]
  const auto s = at::selu(at::mm(feats, sf_w_.t()));
  return normalizeRows(at::mm(s.reshape({n, m * c}), agg_w_));
}

torch::Tensor Aliked::describe(const AlikedDense& d, int64_t b, const torch::Tensor& keypoints,
                               const ImageRegion& region_in) const {
  const auto region = wholeIfEmpty(region_in, d.height, d.width);
  const int64_t n = keypoints.size(0), k = cfg_.K, c = cfg_.dim;
  if (n == 0) return torch::zeros({0, c});
  const auto origin = torch::tensor({static_cast<float>(region.x0), static_cast<float>(region.y0)});
  const auto rel = keypoints.to(torch::kFloat32) - origin;
  // KxK patch of integer pixels around trunc(keypoint), zero outside the image (official get_patches).
  const int64_t lt = (k - 1) / 2;
  const auto d1 = at::arange(k, torch::kLong) - lt;
  const auto dy = d1.view({k, 1}).expand({k, k}).reshape({1, k * k});
  const auto dx = d1.view({1, k}).expand({k, k}).reshape({1, k * k});
  const auto ci = rel.to(torch::kLong);  // trunc, as .long()
  const auto px = ci.select(1, 0).unsqueeze(1) + dx + region.x0;
  const auto py = ci.select(1, 1).unsqueeze(1) + dy + region.y0;
  const auto patch_xy = at::stack({px.reshape({-1}), py.reshape({-1})}, 1).to(torch::kFloat32);
  const auto patches = sampleFeatures(d, b, patch_xy, region).reshape({n, k * k * c});
  const auto features_at = [&](const torch::Tensor& pos) { return sampleFeatures(d, b, pos + origin, region); };
  const double max_offset = static_cast<double>(std::max(region.width, region.height)) / 4.0;
  return sddh(patches, rel, features_at, max_offset);
}

torch::Tensor Aliked::describeDense(const torch::Tensor& fmap, const torch::Tensor& keypoints) const {
  // The official SDDH.forward, literally (get_patches with zero padding, conv2d, grid_sample, einsum).
  const int64_t c = fmap.size(0), h = fmap.size(1), w = fmap.size(2), k = cfg_.K, m = cfg_.M;
  const int64_t n = keypoints.size(0);
  if (n == 0) return torch::zeros({0, c});
  const int64_t lt = (k - 1) / 2, rb = k / 2;
  const auto padded = at::constant_pad_nd(fmap, {lt, rb, lt, rb}, 0.0);
  const auto ci = keypoints.to(torch::kLong);
  std::vector<torch::Tensor> patch_list;
  const auto acc = ci.accessor<int64_t, 2>();
  for (int64_t i = 0; i < n; ++i) patch_list.push_back(padded.narrow(1, acc[i][1], k).narrow(2, acc[i][0], k));
  const auto patch = at::stack(patch_list, 0);  // [N, C, K, K]
  auto off = at::conv2d(patch, off0_conv_w_, off0_b_);
  off = at::conv2d(at::selu(off), off1_w_.view({2 * m, 2 * m, 1, 1}), off1_b_);
  const double max_offset = static_cast<double>(std::max(h, w)) / 4.0;
  off = off.clamp(-max_offset, max_offset).select(3, 0).select(2, 0).view({n, 2, m}).permute({0, 2, 1});
  const auto wh = torch::tensor({static_cast<float>(w - 1), static_cast<float>(h - 1)});
  auto pos = keypoints.unsqueeze(1) + off;
  pos = (2.0 * pos / wh - 1).reshape({1, n * m, 1, 2});
  auto features = at::grid_sampler(fmap.unsqueeze(0), pos, 0, 0, true);  // [1, C, N*M, 1]
  features = features.reshape({c, n, m, 1}).permute({1, 0, 2, 3});
  features = at::selu(at::conv2d(features, sf_w_.view({c, c, 1, 1}))).squeeze(-1);  // [N, C, M]
  const auto descs = at::einsum("ncp,pcd->nd", {features, agg_w_.view({m, c, c})});
  return normalizeRows(descs);
}

std::pair<torch::Tensor, torch::Tensor> Aliked::detect(const AlikedDense& d, int64_t b, const DkdOptions& dkd,
                                                       const ImageRegion& region_in, const torch::Tensor& allowed,
                                                       StageTimes* times) const {
  StageClock clock(times);
  const auto region = wholeIfEmpty(region_in, d.height, d.width);
  const int64_t h = region.height, w = region.width, r = dkd.radius;
  const auto s = d.score[b].narrow(1, region.y0, h).narrow(2, region.x0, w).unsqueeze(0).contiguous();  // [1,1,h,w]
  clock.mark("dkd crop");
  auto nms = simpleNms(s, dkd.radius);
  clock.mark("dkd nms");
  if (r > 0) {
    nms.narrow(2, 0, std::min(r, h)).zero_();
    nms.narrow(3, 0, std::min(r, w)).zero_();
    nms.narrow(2, std::max<int64_t>(h - r, 0), std::min(r, h)).zero_();
    nms.narrow(3, std::max<int64_t>(w - r, 0), std::min(r, w)).zero_();
  }
  if (allowed.defined())
    nms.mul_(allowed[b].narrow(0, region.y0, h).narrow(1, region.x0, w).to(torch::kCPU, nms.scalar_type()));
  const auto flat = nms.view({h * w});
  const auto sflat = s.view({h * w});
  torch::Tensor idx;
  if (dkd.top_k > 0) {
    const auto top = at::topk(flat, std::min<int64_t>(dkd.top_k, h * w));
    idx = std::get<1>(top).masked_select(std::get<0>(top) > 0);
  } else {
    auto mask = flat > dkd.scores_th;
    if (dkd.scores_th <= 0 || mask.sum().item<int64_t>() == 0) mask = flat > sflat.mean();
    idx = mask.nonzero().select(1, 0);
    if (idx.size(0) > dkd.n_limit) {
      const auto order = std::get<1>(at::sort(sflat.index_select(0, idx), 0, true));
      idx = idx.index_select(0, order.narrow(0, 0, dkd.n_limit));
    }
  }
  const int64_t n = idx.size(0);
  clock.mark("dkd select");
  if (n == 0) return {torch::zeros({0, 2}), torch::zeros({0})};
  const auto cx = at::remainder(idx, w), cy = at::div(idx, w, "trunc");
  // Soft-argmax over the (2r+1)^2 window (the official unfold, whose zero padding never applies
  // since the border is removed).
  const int64_t ks = 2 * r + 1;
  const auto g = at::arange(-r, r + 1, torch::kLong);
  const auto gy = g.view({ks, 1}).expand({ks, ks}).reshape({1, ks * ks});
  const auto gx = g.view({1, ks}).expand({ks, ks}).reshape({1, ks * ks});
  const auto py = (cy.unsqueeze(1) + gy).clamp(0, h - 1), px = (cx.unsqueeze(1) + gx).clamp(0, w - 1);
  const auto patch = sflat.index_select(0, (py * w + px).reshape({-1})).view({n, ks * ks});
  const auto max_v = std::get<0>(patch.max(1, true));
  const auto e = at::exp((patch - max_v) / dkd.temperature);
  const auto grid = at::stack({gx.reshape({-1}), gy.reshape({-1})}, 1).to(torch::kFloat32);  // [(2r+1)^2, 2]
  const auto residual = at::mm(e, grid) / e.sum(1, true);
  auto kpts = at::stack({cx, cy}, 1).to(torch::kFloat32) + residual;
  auto scores = sampleBilinear(s[0], kpts).select(1, 0);
  const auto order = std::get<1>(at::sort(scores, 0, true));
  kpts = kpts.index_select(0, order);
  scores = scores.index_select(0, order).contiguous();
  kpts = kpts + torch::tensor({static_cast<float>(region.x0), static_cast<float>(region.y0)});
  clock.mark("dkd refine+sort");
  return {kpts.contiguous(), scores};
}

std::vector<NetFeatures> Aliked::forward(const torch::Tensor& batch, const AlikedRunOptions& options) const {
  c10::InferenceMode guard;
  auto dense = encode(batch);
  if (!batch.device().is_cpu()) dense = onCpu(dense, options.descriptors);
  std::vector<NetFeatures> out(static_cast<std::size_t>(batch.size(0)));
  for (int64_t b = 0; b < batch.size(0); ++b) {
    const ImageRegion region =
        options.regions.empty() ? ImageRegion{} : options.regions.at(static_cast<std::size_t>(b));
    auto& o = out[static_cast<std::size_t>(b)];
    std::tie(o.keypoints, o.scores) = detect(dense, b, options.dkd, region, options.allowed);
    if (options.descriptors) o.descriptors = describe(dense, b, o.keypoints, region);
  }
  return out;
}

}  // namespace dlvins::dnn
