#include "dlvins/dnn/raco.h"

#include <algorithm>

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "dlvins/core/error.h"

namespace dlvins::dnn {

namespace {

constexpr int64_t kC1 = 16, kC2 = 32, kC3 = 64, kC4 = 128, kQ = 32;

void addBn(std::vector<TensorSpec>& s, const std::string& key, int64_t c) {
  for (const char* n : {".weight", ".bias", ".running_mean", ".running_var"}) s.push_back({key + n, {c}});
}

void addRes(std::vector<TensorSpec>& s, const std::string& key, int64_t in, int64_t out) {
  s.push_back({key + ".conv1.weight", {out, in, 3, 3}});
  addBn(s, key + ".bn1", out);
  s.push_back({key + ".conv2.weight", {out, out, 3, 3}});
  addBn(s, key + ".bn2", out);
  s.push_back({key + ".match_dims.weight", {out, in, 1, 1}});
  s.push_back({key + ".match_dims.bias", {out}});
}

ImageRegion wholeIfEmpty(const ImageRegion& r, int64_t h, int64_t w) {
  if (r.width > 0 && r.height > 0) return r;
  return {0, 0, static_cast<int>(w), static_cast<int>(h)};
}

torch::Tensor originOf(const ImageRegion& r) {
  return torch::tensor({static_cast<float>(r.x0), static_cast<float>(r.y0)});
}

/// Reflect padding's index map (PyTorch "reflect": -1 -> 1, n -> n - 2).
torch::Tensor reflectIndex(const torch::Tensor& i, int64_t n) {
  auto r = at::where(i < 0, -i, i);
  return at::where(r > n - 1, 2 * (n - 1) - r, r);
}

/// Re-reads a window [N, C, S, S] whose rows/columns sit at absolute positions y0 + s, x0 + s so
/// that out-of-image positions hold their reflection (which lies inside the window).
torch::Tensor reflectWindow(const torch::Tensor& t, const torch::Tensor& x0, const torch::Tensor& y0, int64_t H,
                            int64_t W) {
  const int64_t n = t.size(0), c = t.size(1), s = t.size(2);
  const auto steps = at::arange(s, torch::kLong).unsqueeze(0);
  const auto ix = reflectIndex(x0.unsqueeze(1) + steps, W) - x0.unsqueeze(1);
  const auto iy = reflectIndex(y0.unsqueeze(1) + steps, H) - y0.unsqueeze(1);
  auto out = at::gather(t, 3, ix.view({n, 1, 1, s}).expand({n, c, s, s}));
  return at::gather(out, 2, iy.view({n, 1, s, 1}).expand({n, c, s, s}));
}

}  // namespace

std::vector<TensorSpec> racoTensorSpecs(bool ranker) {
  std::vector<TensorSpec> s;
  s.push_back({"block1.conv1.weight", {kC1, 3, 3, 3}});
  addBn(s, "block1.bn1", kC1);
  s.push_back({"block1.conv2.weight", {kC1, kC1, 3, 3}});
  addBn(s, "block1.bn2", kC1);
  addRes(s, "block2", kC1, kC2);
  addRes(s, "block3", kC2, kC3);
  addRes(s, "block4", kC3, kC4);
  s.push_back({"conv1.weight", {kQ, kC1, 1, 1}});
  s.push_back({"conv2.weight", {kQ, kC2, 3, 3}});
  s.push_back({"conv3.weight", {kQ, kC3, 3, 3}});
  s.push_back({"conv4.weight", {kQ, kC4, 3, 3}});
  s.push_back({"score_head.0.weight", {8, kC4, 1, 1}});
  s.push_back({"score_head.2.weight", {4, 8, 3, 3}});
  s.push_back({"score_head.4.weight", {4, 4, 3, 3}});
  s.push_back({"score_head.6.weight", {1, 4, 3, 3}});
  if (ranker) {
    addRes(s, "ranker_head.0", 3, 12);
    for (int i = 1; i <= 8; ++i) addRes(s, fmt::format("ranker_head.{}", i), 12, 12);
    s.push_back({"ranker_head.9.weight", {1, 12, 5, 5}});
    s.push_back({"ranker_head.9.bias", {1}});
  }
  s.push_back({"covariance_estimator_head.0.weight", {64, kC4, 3, 3}});
  s.push_back({"covariance_estimator_head.2.weight", {32, 64, 3, 3}});
  s.push_back({"covariance_estimator_head.4.weight", {32, 32, 3, 3}});
  s.push_back({"covariance_estimator_head.6.weight", {3, 32, 1, 1}});
  s.push_back({"covariance_estimator_head.6.bias", {3}});
  return s;
}

Raco::Raco(const StateDict& dict, const std::filesystem::path& file, bool ranker, const std::string& prefix) {
  c10::InferenceMode guard;
  const TensorReader r(dict, file, prefix);
  b1c1_ = r.conv("block1.conv1", kC1, 3, 3, false, "block1.bn1", 1);
  b1c2_ = r.conv("block1.conv2", kC1, kC1, 3, false, "block1.bn2", 1);
  const auto resUnit = [&](const std::string& key, int64_t in, int64_t out) {
    ResUnit u;
    u.c1 = r.conv(key + ".conv1", out, in, 3, false, key + ".bn1", 1);
    u.c2 = r.conv(key + ".conv2", out, out, 3, false, key + ".bn2", 1);
    u.match = r.conv(key + ".match_dims", out, in, 1, true, "", 0);
    return u;
  };
  b2_ = resUnit("block2", kC1, kC2);
  b3_ = resUnit("block3", kC2, kC3);
  b4_ = resUnit("block4", kC3, kC4);
  agg1_ = r.conv("conv1", kQ, kC1, 1, false, "", 0);
  agg2_ = r.conv("conv2", kQ, kC2, 3, false, "", 1);
  agg3_ = r.conv("conv3", kQ, kC3, 3, false, "", 1);
  agg4_ = r.conv("conv4", kQ, kC4, 3, false, "", 1);
  const auto s0 = r.get("score_head.0.weight", {8, kC4, 1, 1});
  for (int64_t i = 0; i < 4; ++i) score0_parts_.push_back(s0.narrow(1, i * kQ, kQ).contiguous());
  score1_ = r.conv("score_head.2", 4, 8, 3, false, "", 1);
  score2_ = r.conv("score_head.4", 4, 4, 3, false, "", 1);
  score3_ = r.conv("score_head.6", 1, 4, 3, false, "", 1);
  if (ranker) {
    ranker_.push_back(resUnit("ranker_head.0", 3, 12));
    for (int i = 1; i <= 8; ++i) ranker_.push_back(resUnit(fmt::format("ranker_head.{}", i), 12, 12));
    ranker_out_ = r.conv("ranker_head.9", 1, 12, 5, true, "", 0);  // reflect-padded by 2 in rankerMap
  }
  cov1_ = r.conv("covariance_estimator_head.0", 64, kC4, 3, false, "", 0);  // reflect padding applied apart
  cov2_ = r.conv("covariance_estimator_head.2", 32, 64, 3, false, "", 0);
  cov3_ = r.conv("covariance_estimator_head.4", 32, 32, 3, false, "", 0);
  cov4_ = r.conv("covariance_estimator_head.6", 3, 32, 1, true, "", 0);
}

void Raco::to(const torch::Device& device) {
  const auto res_to = [&](ResUnit& u) {
    u.c1.to(device);
    u.c2.to(device);
    u.match.to(device);
  };
  for (auto* c : {&b1c1_, &b1c2_, &agg1_, &agg2_, &agg3_, &agg4_, &score1_, &score2_, &score3_, &ranker_out_})
    c->to(device);
  for (auto* u : {&b2_, &b3_, &b4_}) res_to(*u);
  for (auto& u : ranker_) res_to(u);
  for (auto& t : score0_parts_) t = t.to(device);
}

torch::Tensor Raco::res(const ResUnit& u, const torch::Tensor& x) {
  auto out = applyConv(at::selu(applyConv(x, u.c1)), u.c2);
  return at::selu(out.add_(applyConv(x, u.match)));
}

Raco::Dense Raco::encode(const torch::Tensor& batch) const {
  if (batch.dim() != 4 || batch.size(1) != 3 || batch.size(2) % kGridMultiple != 0 ||
      batch.size(3) % kGridMultiple != 0)
    throw InputError(fmt::format("RaCo needs a [B, 3, H, W] batch with H, W multiples of 32, got {}",
                                 fmt::join(batch.sizes().vec(), "x")),
                     {"", 0, "input"});
  Dense d;
  const auto mean = torch::tensor({0.485f, 0.456f, 0.406f}).view({1, 3, 1, 1}).to(batch.device());
  const auto stdev = torch::tensor({0.229f, 0.224f, 0.225f}).view({1, 3, 1, 1}).to(batch.device());
  // ImageNet normalisation (official); channels-last for oneDNN's convolutions.
  d.image = ((batch.to(torch::kFloat32) - mean) / stdev).contiguous(at::MemoryFormat::ChannelsLast);
  const auto x1 = at::selu(applyConv(at::selu(applyConv(d.image, b1c1_)), b1c2_));
  const auto x2 = res(b2_, at::avg_pool2d(x1, {2, 2}, {2, 2}));
  const auto x3 = res(b3_, at::avg_pool2d(x2, {4, 4}, {4, 4}));
  const auto x4 = res(b4_, at::avg_pool2d(x3, {4, 4}, {4, 4}));
  d.x1 = at::selu(applyConv(x1, agg1_));
  d.x2 = at::selu(applyConv(x2, agg2_));
  d.x3 = at::selu(applyConv(x3, agg3_));
  d.x4 = at::selu(applyConv(x4, agg4_));
  const std::vector<int64_t> size = {batch.size(2), batch.size(3)};
  auto s = at::conv2d(d.x1, score0_parts_[0]);
  s.add_(at::upsample_bilinear2d(at::conv2d(d.x2, score0_parts_[1]), size, true));
  s.add_(at::upsample_bilinear2d(at::conv2d(d.x3, score0_parts_[2]), size, true));
  s.add_(at::upsample_bilinear2d(at::conv2d(d.x4, score0_parts_[3]), size, true));
  s = at::selu(s);
  s = at::selu(applyConv(s, score1_));
  s = at::selu(applyConv(s, score2_));
  d.logits = applyConv(s, score3_);  // no sigmoid: RaCo normalises with a global softmax
  return d;
}

torch::Tensor Raco::rankerMap(const Dense& d) const {
  if (ranker_.empty()) throw InputError("RaCo was built without its ranker head", {"", 0, "ranker"});
  auto x = d.image;
  for (const auto& u : ranker_) x = res(u, x);
  return applyConv(at::reflection_pad2d(x, {2, 2, 2, 2}), ranker_out_);
}

torch::Tensor Raco::denseCholeskyMaps(const Dense& d) const {
  const std::vector<int64_t> size = {d.x1.size(2), d.x1.size(3)};
  auto x = at::cat({d.x1, at::upsample_bilinear2d(d.x2, size, true), at::upsample_bilinear2d(d.x3, size, true),
                    at::upsample_bilinear2d(d.x4, size, true)},
                   1);
  for (const auto* c : {&cov1_, &cov2_, &cov3_})
    x = at::leaky_relu(applyConv(at::reflection_pad2d(x, {1, 1, 1, 1}), *c), 0.01);
  return applyConv(x, cov4_);
}

torch::Tensor Raco::covariances(const Dense& d, int64_t b, const torch::Tensor& keypoints,
                                const ImageRegion& region_in) const {
  const int64_t H = d.x1.size(2), W = d.x1.size(3), n = keypoints.size(0);
  if (n == 0) return torch::zeros({0, 2, 2});
  const auto region = wholeIfEmpty(region_in, H, W);
  // Bilinear lookup with border padding on the unpadded map: clamp, then corners clamped too.
  const auto origin = torch::tensor({static_cast<float>(region.x0), static_cast<float>(region.y0)});
  auto pos = keypoints.to(torch::kFloat32) - origin;
  pos = at::stack({pos.select(1, 0).clamp(0, region.width - 1), pos.select(1, 1).clamp(0, region.height - 1)}, 1);
  const auto fl = pos.floor();
  const auto frac = pos - fl;
  const auto cx0 = fl.select(1, 0).to(torch::kLong) + region.x0, cy0 = fl.select(1, 1).to(torch::kLong) + region.y0;
  const auto cx1 = at::minimum(cx0 + 1, torch::full({1}, region.x0 + region.width - 1, torch::kLong));
  const auto cy1 = at::minimum(cy0 + 1, torch::full({1}, region.y0 + region.height - 1, torch::kLong));
  // The head's output is computed on the 2x2 block at (bx, by); its input window is 8x8.
  const auto bx = cx0.clamp(0, W - 2), by = cy0.clamp(0, H - 2);
  const auto steps = at::arange(8, torch::kLong);
  const auto wx = reflectIndex(bx.unsqueeze(1) - 3 + steps, W);  // [N, 8]
  const auto wy = reflectIndex(by.unsqueeze(1) - 3 + steps, H);
  const auto gx = wx.unsqueeze(1).expand({n, 8, 8}), gy = wy.unsqueeze(2).expand({n, 8, 8});
  const auto xy = at::stack({gx.reshape({-1}), gy.reshape({-1})}, 1);
  auto t = pyramidFeatures(d.x1[b], {d.x2[b], d.x3[b], d.x4[b]}, xy).view({n, 8, 8, 4 * kQ}).permute({0, 3, 1, 2});
  t = at::leaky_relu(applyConv(t.contiguous(), cov1_), 0.01);  // [N, 64, 6, 6] at bx - 2 ...
  t = reflectWindow(t, bx - 2, by - 2, H, W);
  t = at::leaky_relu(applyConv(t, cov2_), 0.01);  // [N, 32, 4, 4] at bx - 1 ...
  t = reflectWindow(t, bx - 1, by - 1, H, W);
  t = at::leaky_relu(applyConv(t, cov3_), 0.01);  // [N, 32, 2, 2] at bx ...
  t = applyConv(t, cov4_);                        // [N, 3, 2, 2]
  t = at::stack({at::softplus(t.select(1, 0), 1, 20), t.select(1, 1), at::softplus(t.select(1, 2), 1, 20)}, 1);
  const auto flat = t.reshape({n, 3, 4});
  const auto corner = [&](const torch::Tensor& cx, const torch::Tensor& cy) {
    const auto k = ((cy - by) * 2 + (cx - bx)).view({n, 1, 1}).expand({n, 3, 1});
    return at::gather(flat, 2, k).squeeze(2);  // [N, 3]
  };
  const auto fx = frac.select(1, 0).unsqueeze(1), fy = frac.select(1, 1).unsqueeze(1);
  const auto l = corner(cx0, cy0) * ((1 - fx) * (1 - fy)) + corner(cx1, cy0) * (fx * (1 - fy)) +
                 corner(cx0, cy1) * ((1 - fx) * fy) + corner(cx1, cy1) * (fx * fy);
  const auto l11 = l.select(1, 0), l21 = l.select(1, 1), l22 = l.select(1, 2);
  // Sigma = L L^T with L = [[l11, 0], [l21, l22]].
  return at::stack({at::stack({l11 * l11, l11 * l21}, 1), at::stack({l11 * l21, l21 * l21 + l22 * l22}, 1)}, 1);
}

std::vector<RacoFeatures> Raco::forward(const torch::Tensor& batch, const RacoRunOptions& o,
                                        const Aliked* describer) const {
  c10::InferenceMode guard;
  if (o.nms_size < 1 || o.nms_size % 2 == 0)
    throw InputError(fmt::format("RaCo's NMS window must be odd, got {}", o.nms_size), {"", 0, "nms_radius"});
  if (o.ranker && ranker_.empty()) throw InputError("RaCo was built without its ranker head", {"", 0, "ranker"});
  if (o.descriptors && describer == nullptr)
    throw InputError("RaCo descriptors need an ALIKED describer", {"", 0, "descriptors"});
  auto d = encode(batch);
  auto ranker_map = o.ranker ? rankerMap(d) : torch::Tensor();
  auto aliked = (o.descriptors && describer) ? describer->encode(batch) : AlikedDense();
  if (!batch.device().is_cpu()) {  // selection, covariances and descriptors on the CPU
    d.logits = d.logits.to(torch::kCPU);
    for (auto* t : {&d.x1, &d.x2, &d.x3, &d.x4}) *t = o.covariances ? t->to(torch::kCPU) : torch::Tensor();
    d.image = torch::Tensor();
    if (ranker_map.defined()) ranker_map = ranker_map.to(torch::kCPU);
    if (o.descriptors && describer) aliked = Aliked::onCpu(aliked, true);
  }
  const int64_t H = batch.size(2), W = batch.size(3), k = o.nms_size, r = k / 2;
  std::vector<RacoFeatures> out(static_cast<std::size_t>(batch.size(0)));
  for (int64_t b = 0; b < batch.size(0); ++b) {
    const auto region =
        wholeIfEmpty(o.regions.empty() ? ImageRegion{} : o.regions.at(static_cast<std::size_t>(b)), H, W);
    const int64_t h = region.height, w = region.width;
    const auto logits = d.logits[b][0].narrow(0, region.y0, h).narrow(1, region.x0, w).contiguous();
    const auto probs = at::softmax(logits.reshape({-1}), 0).view({1, 1, h, w});
    auto nms = probs * (probs == at::max_pool2d(probs, {k, k}, {1, 1}, {r, r})).to(torch::kFloat32);
    if (o.allowed.defined())
      nms = nms * o.allowed[b].narrow(0, region.y0, h).narrow(1, region.x0, w).to(torch::kCPU, torch::kFloat32);
    const auto top = at::topk(nms.view({-1}), std::min<int64_t>(o.max_keypoints, h * w));
    const auto idx = std::get<1>(top).masked_select(std::get<0>(top) > 0);
    const int64_t n = idx.size(0);
    auto& f = out[static_cast<std::size_t>(b)];
    if (n == 0) {
      f.keypoints = torch::zeros({0, 2});
      f.scores = torch::zeros({0});
      if (o.covariances) f.covariances = torch::zeros({0, 2, 2});
      if (o.descriptors) f.descriptors = torch::zeros({0, describer->descriptorDim()});
      if (o.ranker) f.ranker_scores = torch::zeros({0});
      continue;
    }
    const auto ix = at::remainder(idx, w), iy = at::div(idx, w, "trunc");
    // Soft-argmax of the raw logits over the k x k patch (zero padded, as nn.Unfold), temperature T.
    const auto g = at::arange(-r, r + 1, torch::kLong);
    const auto gy = g.view({k, 1}).expand({k, k}).reshape({1, k * k}),
               gx = g.view({1, k}).expand({k, k}).reshape({1, k * k});
    const auto py = iy.unsqueeze(1) + gy, px = ix.unsqueeze(1) + gx;
    const auto inside = ((px >= 0) & (px < w) & (py >= 0) & (py < h)).to(torch::kFloat32);
    const auto patch = logits.view({-1})
                           .index_select(0, (py.clamp(0, h - 1) * w + px.clamp(0, w - 1)).reshape({-1}))
                           .view({n, k * k}) *
                       inside;
    const auto p = at::softmax(patch / o.subpixel_temp, 1);
    const auto grid = at::stack({gx.reshape({-1}), gy.reshape({-1})}, 1).to(torch::kFloat32);
    auto kp = at::stack({ix, iy}, 1).to(torch::kFloat32) + at::mm(p, grid);
    // Probabilities read bilinearly with border padding.
    const auto clamped = at::stack({kp.select(1, 0).clamp(0, w - 1), kp.select(1, 1).clamp(0, h - 1)}, 1);
    auto scores = sampleBilinear(probs[0], clamped).select(1, 0);
    auto keep = at::arange(n, torch::kLong);
    if (o.detection_threshold > 0) keep = (scores > o.detection_threshold).nonzero().select(1, 0);
    kp = kp.index_select(0, keep);
    scores = scores.index_select(0, keep);
    torch::Tensor rank;
    if (o.ranker) {
      const auto cl = clamped.index_select(0, keep);
      rank = sampleBilinear(ranker_map[b].narrow(1, region.y0, h).narrow(2, region.x0, w), cl).select(1, 0);
    }
    const auto order = std::get<1>(at::sort(o.ranker ? rank : scores, 0, true));
    kp = kp.index_select(0, order) + originOf(region);
    f.keypoints = kp.contiguous();
    f.scores = scores.index_select(0, order).contiguous();
    if (o.ranker) f.ranker_scores = rank.index_select(0, order).contiguous();
    if (o.covariances) f.covariances = covariances(d, b, f.keypoints, region);
    if (o.descriptors) f.descriptors = describer->describe(aliked, b, f.keypoints, region);
  }
  return out;
}

}  // namespace dlvins::dnn
