#include "dlvins/dnn/lightglue.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>
#include <fmt/format.h>
#include <torch/torch.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/gemm.h"

namespace dlvins::dnn {
namespace {

namespace fs = std::filesystem;

/// Padded tokens get this additive attention bias: finite, so that a padded query row (all keys
/// masked in upstream's formulation, NaN there, zeroed by nan_to_num) stays finite here; its value
/// is never read.
constexpr float kMasked = -1e9f;

/// `matcher.` / `net.` prefixes dropped; `self_attn.N.` / `cross_attn.N.` (the released files)
/// renamed to `transformers.N.self_attn.` / `transformers.N.cross_attn.` (the module layout).
StateDict moduleLayout(const StateDict& dict) {
  StateDict out;
  for (const auto& [key, value] : dict) {
    std::string k = key;
    for (const std::string prefix : {"module.", "matcher.", "net."})
      if (k.rfind(prefix, 0) == 0) k = k.substr(prefix.size());
    for (const std::string block : {"self_attn.", "cross_attn."}) {
      if (k.rfind(block, 0) != 0) continue;
      const auto dot = k.find('.', block.size());
      const std::string n = k.substr(block.size(), dot == std::string::npos ? 0 : dot - block.size());
      if (!n.empty() && std::all_of(n.begin(), n.end(), [](char c) { return std::isdigit(c); }))
        k = "transformers." + n + "." + block + k.substr(dot + 1);
    }
    out[k] = value;
  }
  return out;
}

std::string released(const std::string& module_key) {
  // transformers.N.self_attn.X -> self_attn.N.X (for messages in the layout users know)
  if (module_key.rfind("transformers.", 0) != 0) return module_key;
  const auto a = module_key.find('.', 13);
  const auto b = module_key.find('.', a + 1);
  if (a == std::string::npos || b == std::string::npos) return module_key;
  return module_key.substr(a + 1, b - a - 1) + "." + module_key.substr(13, a - 13) + module_key.substr(b);
}

bool has(const StateDict& d, const std::string& k) { return d.count(k) > 0; }

torch::Tensor keyBias(const std::vector<int64_t>& counts, int64_t length) {
  if (std::all_of(counts.begin(), counts.end(), [&](int64_t c) { return c == length; })) return {};
  auto bias = torch::zeros({static_cast<int64_t>(counts.size()), length});
  for (std::size_t r = 0; r < counts.size(); ++r)
    if (counts[r] < length) bias[static_cast<int64_t>(r)].narrow(0, counts[r], length - counts[r]).fill_(kMasked);
  return bias;
}

/// x + ffn([x, out(ctx)]) (x, ctx [T, d] contiguous).
torch::Tensor ffn(const LightGlue::Ffn& f, const torch::Tensor& x, const torch::Tensor& ctx) {
  const int64_t T = x.size(0), d = x.size(1), d2 = 2 * d;
  auto h = linear(x, f.in_x.wt, f.in_x.b);
  sgemm(false, false, T, d2, d, 1.0f, ctx.data_ptr<float>(), d, f.in_c.data_ptr<float>(), d2, 1.0f, h.data_ptr<float>(),
        d2);
  h = torch::gelu(torch::layer_norm(h, {d2}, f.ln_w, f.ln_b, 1e-5, false));
  auto y = x + f.l3.b;  // residual and bias, then the GEMM accumulates
  sgemm(false, false, T, d, d2, 1.0f, h.data_ptr<float>(), d2, f.l3.wt.data_ptr<float>(), d, 1.0f, y.data_ptr<float>(),
        d);
  return y;
}

}  // namespace

double LightGlueConfig::confidenceThreshold(int layer) const {
  return std::clamp(0.8 + 0.1 * std::exp(-4.0 * layer / n_layers), 0.0, 1.0);
}

torch::Tensor LightGlue::Linear::apply(const torch::Tensor& x2d) const { return linear(x2d, wt, b); }

std::vector<std::pair<std::string, std::vector<int64_t>>> LightGlue::parameterShapes(const LightGlueConfig& c) {
  const int64_t d = c.descriptor_dim, d2 = 2 * d, dh = d / c.num_heads;
  std::vector<std::pair<std::string, std::vector<int64_t>>> s;
  if (c.input_dim != c.descriptor_dim) {
    s.push_back({"input_proj.weight", {d, c.input_dim}});
    s.push_back({"input_proj.bias", {d}});
  }
  s.push_back({"posenc.Wr.weight", {dh / 2, c.add_scale_ori ? 4 : 2}});
  const auto addFfn = [&](const std::string& p) {
    s.push_back({p + "ffn.0.weight", {d2, d2}});
    s.push_back({p + "ffn.0.bias", {d2}});
    s.push_back({p + "ffn.1.weight", {d2}});
    s.push_back({p + "ffn.1.bias", {d2}});
    s.push_back({p + "ffn.3.weight", {d, d2}});
    s.push_back({p + "ffn.3.bias", {d}});
  };
  for (int i = 0; i < c.n_layers; ++i) {
    const std::string sa = fmt::format("self_attn.{}.", i), ca = fmt::format("cross_attn.{}.", i);
    s.push_back({sa + "Wqkv.weight", {3 * d, d}});
    s.push_back({sa + "Wqkv.bias", {3 * d}});
    s.push_back({sa + "out_proj.weight", {d, d}});
    s.push_back({sa + "out_proj.bias", {d}});
    addFfn(sa);
    for (const char* m : {"to_qk", "to_v", "to_out"}) {
      s.push_back({ca + m + ".weight", {d, d}});
      s.push_back({ca + m + ".bias", {d}});
    }
    addFfn(ca);
  }
  for (int i = 0; i < c.n_layers; ++i) {
    const std::string p = fmt::format("log_assignment.{}.", i);
    s.push_back({p + "matchability.weight", {1, d}});
    s.push_back({p + "matchability.bias", {1}});
    s.push_back({p + "final_proj.weight", {d, d}});
    s.push_back({p + "final_proj.bias", {d}});
  }
  for (int i = 0; i + 1 < c.n_layers; ++i) {
    s.push_back({fmt::format("token_confidence.{}.token.0.weight", i), {1, d}});
    s.push_back({fmt::format("token_confidence.{}.token.0.bias", i), {1}});
  }
  return s;
}

std::unique_ptr<LightGlue> LightGlue::fromFile(const fs::path& file, const LightGlueConfig& thresholds) {
  if (file.extension() == ".onnx") return fromStateDict(lightGlueStateDictFromOnnx(file), file, thresholds);
  return fromStateDict(loadCheckpoint(file), file, thresholds);
}

std::unique_ptr<LightGlue> LightGlue::fromStateDict(const StateDict& raw, const fs::path& file,
                                                    const LightGlueConfig& thresholds) {
  const StateDict dict = moduleLayout(raw);
  const auto fail = [&](const std::string& why) -> InputError {
    return InputError("not a LightGlue checkpoint: " + why, {file.string(), 0, ""});
  };
  if (!has(dict, "transformers.0.self_attn.Wqkv.weight"))
    throw fail("no self_attn.0.Wqkv.weight (nor transformers.0.self_attn.Wqkv.weight)");
  if (!has(dict, "posenc.Wr.weight")) throw fail("no posenc.Wr.weight");
  std::unique_ptr<LightGlue> net(new LightGlue());
  LightGlueConfig& c = net->config_;
  c = thresholds;
  net->file_ = file;
  c.n_layers = 0;
  while (has(dict, fmt::format("transformers.{}.self_attn.Wqkv.weight", c.n_layers))) ++c.n_layers;
  const auto& wqkv0 = dict.at("transformers.0.self_attn.Wqkv.weight");
  const auto& wr = dict.at("posenc.Wr.weight");
  if (wqkv0.dim() != 2 || wr.dim() != 2) throw fail("Wqkv / Wr are not matrices");
  const int64_t d = wqkv0.size(1);
  const int64_t dh = 2 * wr.size(0);
  if (dh <= 0 || d % dh != 0 || (wr.size(1) != 2 && wr.size(1) != 4))
    throw fail(fmt::format("posenc.Wr.weight {}x{} does not fit descriptor_dim {}", wr.size(0), wr.size(1), d));
  c.descriptor_dim = static_cast<int>(d);
  c.num_heads = static_cast<int>(d / dh);
  c.add_scale_ori = wr.size(1) == 4;
  net->has_input_proj_ = has(dict, "input_proj.weight");
  c.input_dim = net->has_input_proj_ ? static_cast<int>(dict.at("input_proj.weight").size(-1)) : c.descriptor_dim;

  const auto tensor = [&](const std::string& key, std::vector<int64_t> shape) {
    if (!has(dict, key))
      throw InputError(fmt::format("LightGlue checkpoint lacks '{}'", released(key)), {file.string(), 0, ""});
    return requireTensor(dict, key, shape, file).to(torch::kFloat32).contiguous();
  };
  const auto linear = [&](const std::string& p, int64_t out, int64_t in) {
    return Linear{tensor(p + ".weight", {out, in}).t().contiguous(), tensor(p + ".bias", {out})};
  };
  // The FFN's first layer with the attention output projection `out` folded in (in double).
  const auto ffnOf = [&](const std::string& p, const std::string& out) {
    const auto w0 = tensor(p + ".0.weight", {2 * d, 2 * d}).to(torch::kFloat64);
    const auto b0 = tensor(p + ".0.bias", {2 * d}).to(torch::kFloat64);
    const auto wo = tensor(out + ".weight", {d, d}).to(torch::kFloat64);
    const auto bo = tensor(out + ".bias", {d}).to(torch::kFloat64);
    const auto w0m = w0.narrow(1, d, d);
    Ffn f;
    f.in_x = Linear{w0.narrow(1, 0, d).t().to(torch::kFloat32).contiguous(),
                    (b0 + torch::mv(w0m, bo)).to(torch::kFloat32).contiguous()};
    f.in_c = torch::mm(w0m, wo).t().to(torch::kFloat32).contiguous();
    f.l3 = linear(p + ".3", d, 2 * d);
    f.ln_w = tensor(p + ".1.weight", {2 * d});
    f.ln_b = tensor(p + ".1.bias", {2 * d});
    return f;
  };
  if (net->has_input_proj_) net->input_proj_ = linear("input_proj", d, c.input_dim);
  net->wr_t_ = tensor("posenc.Wr.weight", {dh / 2, wr.size(1)}).t().contiguous();

  // Self-attention: upstream splits Wqkv's output as (heads, head_dim, 3) and applies the rotary
  // embedding to interleaved pairs (2j, 2j+1). We regroup the rows as (3, heads, head_dim) with q
  // and k de-interleaved (even dims first, then odd) so that q, k, v are plain slices and the
  // rotation works on two halves; q.k is unchanged by a permutation applied to both. The SDPA scale
  // head_dim^-1/2 is folded into q's rows (the rotation is linear).
  const int64_t heads = c.num_heads;
  std::vector<int64_t> order;
  for (int64_t s = 0; s < 3; ++s)
    for (int64_t h = 0; h < heads; ++h)
      for (int64_t p = 0; p < dh; ++p) {
        const int64_t j = s == 2 ? p : (p < dh / 2 ? 2 * p : 2 * (p - dh / 2) + 1);
        order.push_back(h * dh * 3 + j * 3 + s);
      }
  const auto order_t = torch::tensor(order, torch::kInt64);
  auto qscale = torch::ones({3 * d});
  qscale.narrow(0, 0, d).fill_(static_cast<float>(1.0 / std::sqrt(static_cast<double>(dh))));
  const float qk_scale = static_cast<float>(std::pow(static_cast<double>(dh), -0.25));
  for (int i = 0; i < c.n_layers; ++i) {
    const std::string sa = fmt::format("transformers.{}.self_attn", i),
                      ca = fmt::format("transformers.{}.cross_attn", i);
    Layer l;
    const auto w = tensor(sa + ".Wqkv.weight", {3 * d, d}).index_select(0, order_t) * qscale.unsqueeze(1);
    const auto b = tensor(sa + ".Wqkv.bias", {3 * d}).index_select(0, order_t) * qscale;
    l.wqkv = Linear{w.t().contiguous(), b.contiguous()};
    l.self_ffn = ffnOf(sa + ".ffn", sa + ".out_proj");
    l.to_qk = linear(ca + ".to_qk", d, d);
    l.to_qk.wt = (l.to_qk.wt * qk_scale).contiguous();
    l.to_qk.b = (l.to_qk.b * qk_scale).contiguous();
    l.to_v = linear(ca + ".to_v", d, d);
    l.cross_ffn = ffnOf(ca + ".ffn", ca + ".to_out");
    net->layers_.push_back(std::move(l));
  }
  const float proj_scale = static_cast<float>(std::pow(static_cast<double>(d), -0.25));
  net->heads_.resize(static_cast<std::size_t>(c.n_layers));
  bool all_heads = true;
  for (int i = 0; i < c.n_layers; ++i) {
    const std::string p = fmt::format("log_assignment.{}", i);
    if (!has(dict, p + ".final_proj.weight") && i + 1 < c.n_layers) {
      all_heads = false;
      continue;
    }
    Head& h = net->heads_[static_cast<std::size_t>(i)];
    h.final_proj = linear(p + ".final_proj", d, d);
    h.final_proj.wt = (h.final_proj.wt * proj_scale).contiguous();
    h.final_proj.b = (h.final_proj.b * proj_scale).contiguous();
    h.matchability = linear(p + ".matchability", 1, d);
    h.present = true;
  }
  bool all_tokens = c.n_layers > 1;
  for (int i = 0; i + 1 < c.n_layers; ++i)
    all_tokens &= has(dict, fmt::format("token_confidence.{}.token.0.weight", i));
  if (all_tokens)
    for (int i = 0; i + 1 < c.n_layers; ++i)
      net->token_.push_back(linear(fmt::format("token_confidence.{}.token.0", i), 1, d));
  // Early exit and pruning both read the assignment head of the layer they stop at.
  if (net->token_.empty() || !all_heads) c.depth_confidence = -1;
  if (!all_heads) c.width_confidence = -1;
  return net;
}

void LightGlue::setAdaptive(double depth_confidence, double width_confidence) {
  const bool all_heads = std::all_of(heads_.begin(), heads_.end(), [](const Head& h) { return h.present; });
  config_.depth_confidence = token_.empty() || !all_heads ? -1 : depth_confidence;
  config_.width_confidence = all_heads ? width_confidence : -1;
}

torch::Tensor LightGlue::layerForward(int layer, const torch::Tensor& x, const torch::Tensor& cos,
                                      const torch::Tensor& sin, const torch::Tensor& key_bias, int pairs) const {
  const Layer& l = layers_[static_cast<std::size_t>(layer)];
  const int64_t R = x.size(0), L = x.size(1), d = x.size(2), H = config_.num_heads, dh = d / H, half = dh / 2;
  const int64_t P = pairs, LL = L * L;
  // Every GEMM below reads its operands in place through leading dimensions: a head's rows of a
  // [rows, L, H, dh] tensor are an L x dh matrix with stride d (3d inside Wqkv's output).
  const auto gemms = [&](int64_t count, bool ta, bool tb, int64_t M, int64_t N, int64_t K, const float* A, int64_t lda,
                         const float* B, int64_t ldb, float* C, int64_t ldc, auto offsets) {
    if (count >= at::get_num_threads()) {
      batchedSgemm(count, ta, tb, M, N, K, A, lda, B, ldb, C, ldc, offsets);
    } else {  // too few to share out: each GEMM on all threads
      for (int64_t g = 0; g < count; ++g) {
        const auto [oa, ob, oc] = offsets(g);
        sgemm(ta, tb, M, N, K, 1.0f, A + oa, lda, B + ob, ldb, 0.0f, C + oc, ldc);
      }
    }
  };
  using Off = std::tuple<int64_t, int64_t, int64_t>;
  // --- self-attention (both images of every pair in one batch of R = 2P)
  auto xf = x.reshape({R * L, d});
  const auto qkv = l.wqkv.apply(xf);  // [R*L, 3d] = (r, l, {q,k,v}, h, j)
  const auto qkv5 = qkv.view({R, L, 3, H, dh});
  const auto rotate = [&](const torch::Tensor& t) {  // [R, L, H, dh] -> contiguous
    const auto a = t.narrow(-1, 0, half), b = t.narrow(-1, half, half);
    return torch::cat({a * cos - b * sin, b * cos + a * sin}, -1);
  };
  const auto q = rotate(qkv5.select(2, 0)), k = rotate(qkv5.select(2, 1));
  auto sim = torch::empty({R, H, L, L});
  gemms(R * H, false, true, L, L, dh, q.data_ptr<float>(), d, k.data_ptr<float>(), d, sim.data_ptr<float>(), L,
        [&](int64_t g) {
          return Off{(g / H) * L * d + (g % H) * dh, (g / H) * L * d + (g % H) * dh, g * LL};
        });
  if (key_bias.defined()) sim.add_(key_bias.view({R, 1, 1, L}));
  const auto attn = torch::softmax(sim, -1);
  auto ctx = torch::empty({R * L, d});
  gemms(R * H, false, false, L, dh, L, attn.data_ptr<float>(), L, qkv.data_ptr<float>(), 3 * d, ctx.data_ptr<float>(),
        d, [&](int64_t g) {
          return Off{g * LL, (g / H) * L * 3 * d + 2 * d + (g % H) * dh, (g / H) * L * d + (g % H) * dh};
        });
  xf = ffn(l.self_ffn, xf, ctx);
  // --- cross-attention: image 0 of pair p (row p) with image 1 (row P + p), one shared similarity
  const auto qk = l.to_qk.apply(xf), v = l.to_v.apply(xf);  // [R*L, d]
  auto s01 = torch::empty({P, H, L, L});
  gemms(P * H, false, true, L, L, dh, qk.data_ptr<float>(), d, qk.data_ptr<float>(), d, s01.data_ptr<float>(), L,
        [&](int64_t g) {
          return Off{(g / H) * L * d + (g % H) * dh, (P + g / H) * L * d + (g % H) * dh, g * LL};
        });
  torch::Tensor a01, a10t;
  if (key_bias.defined()) {
    a01 = torch::softmax(s01 + key_bias.narrow(0, P, P).view({P, 1, 1, L}), -1);
    a10t = torch::softmax(s01 + key_bias.narrow(0, 0, P).view({P, 1, L, 1}), -2);
  } else {
    a01 = torch::softmax(s01, -1);
    a10t = torch::softmax(s01, -2);
  }
  a01 = a01.contiguous(), a10t = a10t.contiguous();
  auto m = torch::empty({R * L, d});
  // m0 = a01 v1 into rows of image 0, m1 = a10t^T v0 into rows of image 1
  gemms(P * H, false, false, L, dh, L, a01.data_ptr<float>(), L, v.data_ptr<float>(), d, m.data_ptr<float>(), d,
        [&](int64_t g) {
          return Off{g * LL, (P + g / H) * L * d + (g % H) * dh, (g / H) * L * d + (g % H) * dh};
        });
  gemms(P * H, true, false, L, dh, L, a10t.data_ptr<float>(), L, v.data_ptr<float>(), d, m.data_ptr<float>(), d,
        [&](int64_t g) {
          return Off{g * LL, (g / H) * L * d + (g % H) * dh, (P + g / H) * L * d + (g % H) * dh};
        });
  return ffn(l.cross_ffn, xf, m).view({R, L, d});
}

LightGlueResult LightGlue::assign(int layer, const torch::Tensor& d0, const torch::Tensor& d1,
                                  const torch::Tensor& ind0, const torch::Tensor& ind1) const {
  const Head& h = heads_[static_cast<std::size_t>(layer)];
  LightGlueResult r;
  r.layers = layer + 1;
  r.kept0 = ind0;
  r.kept1 = ind1;
  const int64_t m = d0.size(0), n = d1.size(0);
  const auto sim = torch::matmul(h.final_proj.apply(d0), h.final_proj.apply(d1).t());
  const auto z0 = h.matchability.apply(d0), z1 = h.matchability.apply(d1);  // [m, 1], [n, 1]
  auto scores = torch::zeros({m + 1, n + 1});
  scores.narrow(0, 0, m).narrow(1, 0, n).copy_(torch::log_softmax(sim, 1) + torch::log_softmax(sim, 0) +
                                               torch::log_sigmoid(z0) + torch::log_sigmoid(z1).t());
  scores.narrow(0, 0, m).select(1, n).copy_(torch::log_sigmoid(-z0).squeeze(1));
  scores.select(0, m).narrow(0, 0, n).copy_(torch::log_sigmoid(-z1).squeeze(1));
  r.log_assignment = scores;
  // filter_matches: mutual argmax of the inner matrix, score exp(max) above the threshold.
  const auto inner = scores.narrow(0, 0, m).narrow(1, 0, n);
  const auto [max0, arg0] = inner.max(1);
  const auto arg1 = std::get<1>(inner.max(0));
  const auto a0 = arg0.accessor<int64_t, 1>(), a1 = arg1.accessor<int64_t, 1>();
  const auto v0 = max0.accessor<float, 1>();
  const auto k0 = ind0.accessor<int64_t, 1>(), k1 = ind1.accessor<int64_t, 1>();
  const auto th = static_cast<float>(config_.filter_threshold);
  std::vector<std::pair<int, std::pair<int, float>>> out;
  for (int64_t i = 0; i < m; ++i) {
    const int64_t j = a0[i];
    const float s = std::exp(v0[i]);
    if (a1[j] == i && s > th) out.push_back({static_cast<int>(k0[i]), {static_cast<int>(k1[j]), s}});
  }
  std::sort(out.begin(), out.end());
  for (const auto& [i, js] : out) {
    r.i.push_back(i);
    r.j.push_back(js.first);
    r.scores.push_back(js.second);
  }
  return r;
}

std::vector<LightGlueResult> LightGlue::match(const std::vector<std::pair<LightGlueImage, LightGlueImage>>& pairs,
                                              LightGlueTrace* trace) const {
  std::vector<LightGlueResult> results(pairs.size());
  std::vector<int64_t> slot_pair;  // batch slot -> index into `pairs`
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const auto& [a, b] = pairs[p];
    for (const auto* im : {&a, &b}) {
      if (im->descriptors.size(0) != im->keypoints.size(0))
        throw InputError(fmt::format("{} keypoints but {} descriptors", im->keypoints.size(0), im->descriptors.size(0)),
                         {file_.string(), 0, "descriptors"});
      if (im->descriptors.size(0) > 0 && im->descriptors.size(1) != config_.input_dim)
        throw InputError(fmt::format("{}-d descriptors given, the checkpoint takes {}-d (input_proj)",
                                     im->descriptors.size(1), config_.input_dim),
                         {file_.string(), 0, "descriptors"});
      if (im->keypoints.size(0) > 0 && im->keypoints.size(1) != (config_.add_scale_ori ? 4 : 2))
        throw InputError(fmt::format("keypoints have {} columns, the checkpoint takes {} (add_scale_ori)",
                                     im->keypoints.size(1), config_.add_scale_ori ? 4 : 2),
                         {file_.string(), 0, "keypoints"});
    }
    if (a.keypoints.size(0) >= 2 && b.keypoints.size(0) >= 2) slot_pair.push_back(static_cast<int64_t>(p));
  }
  if (slot_pair.empty()) return results;

  // Rows: image 0 of slot s at row s, image 1 at row P + s; padded to the longest, masked.
  auto P = static_cast<int64_t>(slot_pair.size());
  int64_t R = 2 * P, L = 0;
  std::vector<int64_t> counts(static_cast<std::size_t>(R)), original(static_cast<std::size_t>(R));
  for (int64_t s = 0; s < P; ++s) {
    const auto& pr = pairs[static_cast<std::size_t>(slot_pair[static_cast<std::size_t>(s)])];
    counts[static_cast<std::size_t>(s)] = pr.first.keypoints.size(0);
    counts[static_cast<std::size_t>(P + s)] = pr.second.keypoints.size(0);
  }
  original = counts;
  L = *std::max_element(counts.begin(), counts.end());
  const int64_t d = config_.descriptor_dim, kdim = config_.add_scale_ori ? 4 : 2;
  auto desc = torch::zeros({R, L, config_.input_dim});
  auto kpts = torch::zeros({R, L, kdim});
  for (int64_t r = 0; r < R; ++r) {
    const auto& pr = pairs[static_cast<std::size_t>(slot_pair[static_cast<std::size_t>(r % P)])];
    const LightGlueImage& im = r < P ? pr.first : pr.second;
    desc[r].narrow(0, 0, counts[static_cast<std::size_t>(r)]).copy_(im.descriptors);
    kpts[r].narrow(0, 0, counts[static_cast<std::size_t>(r)]).copy_(im.keypoints);
  }
  torch::Tensor x = has_input_proj_ ? input_proj_.apply(desc.view({R * L, -1})).view({R, L, d}) : desc;
  const auto enc = torch::matmul(kpts, wr_t_);                      // [R, L, head_dim/2]
  auto cos = enc.cos().unsqueeze(2), sin = enc.sin().unsqueeze(2);  // [R, L, 1, half]
  auto ind = torch::arange(L, torch::kInt64).expand({R, L}).contiguous();
  auto bias = keyBias(counts, L);
  if (trace && slot_pair[0] == 0) {
    trace->encoding0 = enc[0].narrow(0, 0, counts[0]).clone();
    trace->encoding1 = enc[P].narrow(0, 0, counts[static_cast<std::size_t>(P)]).clone();
  }
  const bool early_exit = config_.depth_confidence > 0 && !token_.empty();
  const bool pruning = config_.width_confidence > 0;

  // Drops the slots whose flag is set (they are finished) from every per-row tensor.
  const auto dropSlots = [&](const std::vector<char>& done) {
    std::vector<int64_t> rows, keep_slots;
    for (int64_t s = 0; s < P; ++s)
      if (!done[static_cast<std::size_t>(s)]) keep_slots.push_back(s);
    if (static_cast<int64_t>(keep_slots.size()) == P) return;
    for (const int64_t s : keep_slots) rows.push_back(s);
    for (const int64_t s : keep_slots) rows.push_back(P + s);
    const auto idx = torch::tensor(rows, torch::kInt64);
    std::vector<int64_t> c2, o2, sp2;
    for (const int64_t r : rows) {
      c2.push_back(counts[static_cast<std::size_t>(r)]);
      o2.push_back(original[static_cast<std::size_t>(r)]);
    }
    for (const int64_t s : keep_slots) sp2.push_back(slot_pair[static_cast<std::size_t>(s)]);
    counts = c2, original = o2, slot_pair = sp2;
    P = static_cast<int64_t>(keep_slots.size());
    R = 2 * P;
    if (P == 0) return;
    x = x.index_select(0, idx), cos = cos.index_select(0, idx), sin = sin.index_select(0, idx);
    ind = ind.index_select(0, idx);
    L = *std::max_element(counts.begin(), counts.end());
    if (L < x.size(1)) {
      x = x.narrow(1, 0, L).contiguous(), ind = ind.narrow(1, 0, L).contiguous();
      cos = cos.narrow(1, 0, L).contiguous(), sin = sin.narrow(1, 0, L).contiguous();
    }
    bias = keyBias(counts, L);
  };
  const auto finish = [&](int64_t s, int layer) {
    const auto c0 = counts[static_cast<std::size_t>(s)], c1 = counts[static_cast<std::size_t>(P + s)];
    auto& out = results[static_cast<std::size_t>(slot_pair[static_cast<std::size_t>(s)])];
    if (c0 == 0 || c1 == 0) {
      out.layers = layer + 1;  // everything pruned on a side: no matches (upstream returns none)
      return;
    }
    out = assign(layer, x[s].narrow(0, 0, c0), x[P + s].narrow(0, 0, c1), ind[s].narrow(0, 0, c0),
                 ind[P + s].narrow(0, 0, c1));
  };

  for (int i = 0; i < config_.n_layers; ++i) {
    x = layerForward(i, x, cos, sin, bias, static_cast<int>(P));
    if (trace && slot_pair[0] == 0) {
      trace->desc0.push_back(x[0].narrow(0, 0, counts[0]).clone());
      trace->desc1.push_back(x[P].narrow(0, 0, counts[static_cast<std::size_t>(P)]).clone());
    }
    if (i == config_.n_layers - 1) {
      // The pairs' assignment heads side by side (each result has its own slot).
      const bool inference = c10::InferenceMode::is_enabled();  // thread-local: carried to the workers
      at::parallel_for(0, P, 1, [&](int64_t begin, int64_t end) {
        c10::InferenceMode guard(inference);
        for (int64_t s = begin; s < end; ++s) finish(s, i);
      });
      break;
    }
    const auto threshold = static_cast<float>(config_.confidenceThreshold(i));
    torch::Tensor token;
    if (early_exit) {
      token = torch::sigmoid(token_[static_cast<std::size_t>(i)].apply(x.view({R * L, d}))).view({R, L});
      const auto tk = token.accessor<float, 2>();
      std::vector<char> done(static_cast<std::size_t>(P), 0);
      for (int64_t s = 0; s < P; ++s) {
        int64_t unconfident = 0;
        for (const int64_t r : {s, P + s})
          for (int64_t t = 0; t < counts[static_cast<std::size_t>(r)]; ++t) unconfident += tk[r][t] < threshold;
        const auto points = original[static_cast<std::size_t>(s)] + original[static_cast<std::size_t>(P + s)];
        const float ratio = 1.0f - static_cast<float>(unconfident) / static_cast<float>(points);
        if (ratio > static_cast<float>(config_.depth_confidence)) {
          finish(s, i);
          done[static_cast<std::size_t>(s)] = 1;
        }
      }
      if (std::any_of(done.begin(), done.end(), [](char f) { return f != 0; })) {
        std::vector<int64_t> rows;
        for (int64_t s = 0; s < P; ++s)
          if (!done[static_cast<std::size_t>(s)]) rows.push_back(s);
        for (int64_t s = 0; s < P; ++s)
          if (!done[static_cast<std::size_t>(s)]) rows.push_back(P + s);
        token = token.index_select(0, torch::tensor(rows, torch::kInt64));
        dropSlots(done);
        if (P == 0) break;
        token = token.narrow(1, 0, L);
      }
    }
    if (!pruning) continue;
    auto keep =
        torch::sigmoid(heads_[static_cast<std::size_t>(i)].matchability.apply(x.view({R * L, d}))).view({R, L}) >
        static_cast<float>(1.0 - config_.width_confidence);
    if (token.defined()) keep.logical_or_(token <= threshold);
    const auto kp = keep.accessor<bool, 2>();
    std::vector<std::vector<int64_t>> kept(static_cast<std::size_t>(R));
    bool changed = false;
    for (int64_t r = 0; r < R; ++r) {
      for (int64_t t = 0; t < counts[static_cast<std::size_t>(r)]; ++t)
        if (kp[r][t]) kept[static_cast<std::size_t>(r)].push_back(t);
      changed |= static_cast<int64_t>(kept[static_cast<std::size_t>(r)].size()) != counts[static_cast<std::size_t>(r)];
    }
    if (!changed) continue;
    int64_t L2 = 0;
    for (const auto& k : kept) L2 = std::max<int64_t>(L2, static_cast<int64_t>(k.size()));
    auto idx = torch::zeros({R, std::max<int64_t>(L2, 1)}, torch::kInt64);
    auto ia = idx.accessor<int64_t, 2>();
    for (int64_t r = 0; r < R; ++r) {
      const auto& k = kept[static_cast<std::size_t>(r)];
      for (std::size_t t = 0; t < k.size(); ++t) ia[r][static_cast<int64_t>(t)] = k[t];
      counts[static_cast<std::size_t>(r)] = static_cast<int64_t>(k.size());
    }
    L = idx.size(1);
    x = x.gather(1, idx.unsqueeze(-1).expand({R, L, d}));
    const auto half = cos.size(-1);
    cos = cos.gather(1, idx.view({R, L, 1, 1}).expand({R, L, 1, half}));
    sin = sin.gather(1, idx.view({R, L, 1, 1}).expand({R, L, 1, half}));
    ind = ind.gather(1, idx);
    bias = keyBias(counts, L);
    // A pair with a side pruned to nothing ends here without matches (upstream: loop break).
    std::vector<char> empty(static_cast<std::size_t>(P), 0);
    bool any_empty = false;
    for (int64_t s = 0; s < P; ++s)
      if (counts[static_cast<std::size_t>(s)] == 0 || counts[static_cast<std::size_t>(P + s)] == 0) {
        finish(s, i);
        empty[static_cast<std::size_t>(s)] = 1;
        any_empty = true;
      }
    if (any_empty) {
      dropSlots(empty);
      if (P == 0) break;
    }
  }
  return results;
}

}  // namespace dlvins::dnn
