#include "dlvins/dnn/aliked_ops.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <ctime>

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <cmath>

#include "dlvins/dnn/vector_clones.h"
#include "dlvins/dnn/vector_math.h"

namespace dlvins::dnn {

int64_t profileClockNs() {
  static const clockid_t clock = std::getenv("DLVINS_WALL_CLOCK") ? CLOCK_MONOTONIC : CLOCK_PROCESS_CPUTIME_ID;
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

StageClock::StageClock(StageTimes* times) : times_(times) {
  if (times_) last_ns_ = profileClockNs();
}

void StageClock::mark(const char* name) {
  if (!times_) return;
  const int64_t t = profileClockNs();
  times_->emplace_back(name, static_cast<double>(t - last_ns_) * 1e-6);
  last_ns_ = t;
}

namespace {
std::atomic<bool> g_portable{false};
}  // namespace

void setPortableKernels(bool on) { g_portable = on; }
bool portableKernels() { return g_portable; }
bool fastKernels(const torch::Tensor& x) { return x.device().is_cpu() && !g_portable; }

void ConvUnit::to(const torch::Device& device) {
  if (weight.defined()) weight = weight.to(device);  // undefined: a head the checkpoint lacks
  if (bias.defined()) bias = bias.to(device);
}

torch::Tensor TensorReader::get(const std::string& key, const std::vector<int64_t>& shape) const {
  return requireTensor(dict_, prefix_ + key, shape, file_).to(torch::kFloat32).contiguous();
}

ConvUnit TensorReader::conv(const std::string& conv_key, int64_t o, int64_t i, int64_t k, bool bias,
                            const std::string& bn_key, int64_t padding) const {
  ConvUnit c;
  c.padding = padding;
  auto w = get(conv_key + ".weight", {o, i, k, k});
  auto b = bias ? get(conv_key + ".bias", {o}) : torch::zeros({o});
  if (!bn_key.empty()) {
    const auto gamma = get(bn_key + ".weight", {o});
    const auto beta = get(bn_key + ".bias", {o});
    const auto mean = get(bn_key + ".running_mean", {o});
    const auto var = get(bn_key + ".running_var", {o});
    const auto scale = gamma / at::sqrt(var + 1e-5);  // BatchNorm2d's default eps
    w = w * scale.view({o, 1, 1, 1});
    b = (b - mean) * scale + beta;
  }
  c.weight = w.contiguous();
  c.bias = b.contiguous();
  return c;
}

torch::Tensor applyConv(const torch::Tensor& x, const ConvUnit& c) {
  if (!fastKernels(x)) return at::conv2d(x, c.weight, c.bias, 1, c.padding);
  return at::mkldnn_convolution(x.contiguous(at::MemoryFormat::ChannelsLast), c.weight, c.bias, {c.padding, c.padding},
                                {1, 1}, {1, 1}, 1);
}

torch::Tensor deformConv3x3(const torch::Tensor& x, const torch::Tensor& offset, const torch::Tensor& weight,
                            const torch::Tensor& bias) {
  const int64_t B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3);
  const int64_t O = weight.size(0);
  const auto opts = x.options();
  // Base sampling positions of the 9 taps: (y + row - 1, x + col - 1).
  const auto ys = at::arange(H, opts).view({1, 1, H, 1});
  const auto xs = at::arange(W, opts).view({1, 1, 1, W});
  const auto taps = at::arange(9, opts);
  const auto tap_row = (at::floor(taps / 3) - 1).view({1, 9, 1, 1});
  const auto tap_col = (at::remainder(taps, 3) - 1).view({1, 9, 1, 1});
  const auto off = offset.view({B, 9, 2, H, W});
  const auto py = ys + tap_row + off.select(2, 0);  // [B, 9, H, W]
  const auto px = xs + tap_col + off.select(2, 1);
  // grid_sample with align_corners=True maps -1..1 onto pixel centres 0..size-1; zero padding
  // per out-of-range corner is exactly torchvision's bilinear_interpolate.
  const double sx = W > 1 ? 2.0 / static_cast<double>(W - 1) : 0.0;
  const double sy = H > 1 ? 2.0 / static_cast<double>(H - 1) : 0.0;
  const auto grid = at::stack({px * sx - 1.0, py * sy - 1.0}, -1).view({B, 9 * H, W, 2});
  const auto sampled = at::grid_sampler(x, grid, /*bilinear*/ 0, /*zeros*/ 0, /*align_corners*/ true);
  // [B, C, 9H, W] -> columns [B, C*9, H*W] in the weight's (c, row, col) order.
  const auto cols = sampled.view({B, C * 9, H * W});
  auto out = at::matmul(weight.view({O, C * 9}), cols);  // [B, O, HW]
  out.add_(bias.view({1, O, 1}));
  return out.view({B, O, H, W});
}

torch::Tensor deformConv3x3ChannelsLast(const torch::Tensor& x, const torch::Tensor& offset,
                                        const torch::Tensor& weight_cols, const torch::Tensor& bias,
                                        StageTimes* times) {
  StageClock clock(times);
  const int64_t B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3), O = bias.size(0);
  const auto xin = x.permute({0, 2, 3, 1}).contiguous();       // [B, H, W, C]
  const auto off = offset.permute({0, 2, 3, 1}).contiguous();  // [B, H, W, 18]
  auto cols = torch::empty({B, H * W, 9 * C});
  const float* xp = xin.data_ptr<float>();
  const float* op = off.data_ptr<float>();
  float* cp = cols.data_ptr<float>();
  at::parallel_for(0, B * H, 1, [&](int64_t begin, int64_t end) {
    for (int64_t by = begin; by < end; ++by) {
      const int64_t b = by / H, y = by % H;
      const float* img = xp + b * H * W * C;
      for (int64_t x0 = 0; x0 < W; ++x0) {
        const float* o = op + ((b * H + y) * W + x0) * 18;
        float* col = cp + ((b * H + y) * W + x0) * 9 * C;
        for (int64_t k = 0; k < 9; ++k, col += C) {
          const float py = static_cast<float>(y - 1 + k / 3) + o[2 * k];
          const float px = static_cast<float>(x0 - 1 + k % 3) + o[2 * k + 1];
          std::fill(col, col + C, 0.f);
          if (!(py > -1.f && py < static_cast<float>(H) && px > -1.f && px < static_cast<float>(W))) continue;
          const float fy = std::floor(py), fx = std::floor(px);
          const auto yl = static_cast<int64_t>(fy), xl = static_cast<int64_t>(fx);
          const float ly = py - fy, lx = px - fx;
          const float w00 = (1 - ly) * (1 - lx), w01 = (1 - ly) * lx, w10 = ly * (1 - lx), w11 = ly * lx;
          const auto add = [&](int64_t yy, int64_t xx, float wgt) {
            if (yy < 0 || yy >= H || xx < 0 || xx >= W || wgt == 0.f) return;
            const float* v = img + (yy * W + xx) * C;
            for (int64_t c = 0; c < C; ++c) col[c] += wgt * v[c];
          };
          add(yl, xl, w00);
          add(yl, xl + 1, w01);
          add(yl + 1, xl, w10);
          add(yl + 1, xl + 1, w11);
        }
      }
    }
  });
  clock.mark("  dcn im2col");
  // The product with the weights as a 1x1 oneDNN convolution of the columns seen as a
  // channels-last [B, 9C, H, W] map (a view): oneDNN's GEMM, not the generic BLAS.
  const auto cols_map = cols.view({B, H, W, 9 * C}).permute({0, 3, 1, 2});
  auto out =
      at::mkldnn_convolution(cols_map, weight_cols.t().reshape({O, 9 * C, 1, 1}), bias, {0, 0}, {1, 1}, {1, 1}, 1);
  clock.mark("  dcn matmul");
  return out;  // channels-last [B, O, H, W]
}

void DeformUnit::prepare() {
  const int64_t O = main.weight.size(0), C = main.weight.size(1);
  weight_cols = main.weight.permute({2, 3, 1, 0}).reshape({9 * C, O}).contiguous();  // (tap, c) x O
}

void DeformUnit::to(const torch::Device& device) {
  offset.to(device);
  main.to(device);  // weight_cols stays: only the CPU kernel reads it
}

torch::Tensor DeformUnit::forward(const torch::Tensor& x, StageTimes* times) const {
  StageClock clock(times);
  const double max_offset = static_cast<double>(std::max(x.size(2), x.size(3))) / 4.0;
  const auto off = applyConv(x, offset).clamp_(-max_offset, max_offset);
  clock.mark("  dcn offset conv");
  if (!fastKernels(x)) return deformConv3x3(x, off, main.weight, main.bias);
  return deformConv3x3ChannelsLast(x, off, weight_cols, main.bias, times);
}

namespace {

// The separable (2r+1)^2 max filter (values outside the map ignored, as max_pool2d's -inf
// padding) in two passes, each over a range of rows: rows into `tmp`, then columns of `tmp`.
DLVINS_VECTOR_CLONES void maxFilterRows(const float* in, float* tmp, int64_t y0, int64_t y1, int64_t w, int64_t r) {
  // t[x] = max(in[x - r .. x + r] within the row), one shifted max per offset (vectorisable).
  for (int64_t y = y0; y < y1; ++y) {
    const float* row = in + y * w;
    float* t = tmp + y * w;
    std::copy(row, row + w, t);
    for (int64_t d = 1; d <= r && d < w; ++d) {
      for (int64_t x = 0; x < w - d; ++x) t[x] = std::max(t[x], row[x + d]);
      for (int64_t x = d; x < w; ++x) t[x] = std::max(t[x], row[x - d]);
    }
  }
}

DLVINS_VECTOR_CLONES void maxFilterCols(const float* tmp, float* out, int64_t y0, int64_t y1, int64_t h, int64_t w,
                                        int64_t r) {
  for (int64_t y = y0; y < y1; ++y) {
    const int64_t a = std::max<int64_t>(0, y - r), b = std::min<int64_t>(h - 1, y + r);
    float* o = out + y * w;
    std::copy(tmp + a * w, tmp + a * w + w, o);
    for (int64_t i = a + 1; i <= b; ++i) {
      const float* t = tmp + i * w;
      for (int64_t x = 0; x < w; ++x) o[x] = std::max(o[x], t[x]);
    }
  }
}

}  // namespace

void separableMaxFilter(const float* in, float* out, float* tmp, int64_t h, int64_t w, int64_t r) {
  at::parallel_for(0, h, 16, [&](int64_t y0, int64_t y1) { maxFilterRows(in, tmp, y0, y1, w, r); });
  at::parallel_for(0, h, 16, [&](int64_t y0, int64_t y1) { maxFilterCols(tmp, out, y0, y1, h, w, r); });
}

namespace {

// upsample_bilinear2d's source index with align_corners=True: src = dst * (in - 1) / (out - 1)
// in float, i0 = floor, i1 = i0 + 1 unless at the last row/column, weights (1 - l, l).
struct UpTap {
  int64_t i0, i1;
  float l0, l1;
};

std::vector<UpTap> upTaps(int64_t in, int64_t out) {
  std::vector<UpTap> t(static_cast<std::size_t>(out));
  const float scale = out > 1 ? static_cast<float>(in - 1) / static_cast<float>(out - 1) : 0.f;
  for (int64_t d = 0; d < out; ++d) {
    const float real = scale * static_cast<float>(d);
    const auto i0 = static_cast<int64_t>(real);
    const float l1 = real - static_cast<float>(i0);
    t[static_cast<std::size_t>(d)] = {i0, i0 + (i0 < in - 1 ? 1 : 0), 1.f - l1, l1};
  }
  return t;
}

// One output row: row[x, c] += bilinear of the source rows r0, r1 (weights ly0, ly1), separably:
// the two rows blended into `blend` (the source width x channels), then two taps per pixel.
DLVINS_VECTOR_CLONES void addUpsampledRow(float* row, int64_t width, int64_t channels, const float* r0, const float* r1,
                                          int64_t src_width, float ly0, float ly1, const UpTap* tx, float* blend) {
  for (int64_t i = 0; i < src_width * channels; ++i) blend[i] = ly0 * r0[i] + ly1 * r1[i];
  for (int64_t x = 0; x < width; ++x) {
    const UpTap& t = tx[x];
    const float* a0 = blend + t.i0 * channels;
    const float* a1 = blend + t.i1 * channels;
    float* o = row + x * channels;
    for (int64_t c = 0; c < channels; ++c) o[c] += t.l0 * a0[c] + t.l1 * a1[c];
  }
}

}  // namespace

void addUpsampled(torch::Tensor& acc, const std::vector<torch::Tensor>& levels) {
  const int64_t B = acc.size(0), C = acc.size(1), H = acc.size(2), W = acc.size(3);
  if (!fastKernels(acc)) {
    for (const auto& l : levels) acc.add_(at::upsample_bilinear2d(l, {H, W}, true));
    return;
  }
  TORCH_CHECK(acc.scalar_type() == torch::kFloat32 && acc.is_contiguous(at::MemoryFormat::ChannelsLast),
              "addUpsampled: channels-last float accumulator expected");
  struct Level {
    torch::Tensor map;  // channels-last
    int64_t h, w;
    std::vector<UpTap> ty, tx;
  };
  std::vector<Level> ls;
  for (const auto& l : levels) {
    TORCH_CHECK(l.size(0) == B && l.size(1) == C, "addUpsampled: level batch/channels differ");
    ls.push_back({l.to(torch::kFloat32).contiguous(at::MemoryFormat::ChannelsLast), l.size(2), l.size(3),
                  upTaps(l.size(2), H), upTaps(l.size(3), W)});
  }
  float* out = acc.data_ptr<float>();
  int64_t widest = 0;
  for (const auto& L : ls) widest = std::max(widest, L.w);
  at::parallel_for(0, B * H, 16, [&](int64_t begin, int64_t end) {
    std::vector<float> blend(static_cast<std::size_t>(widest * C));
    for (int64_t by = begin; by < end; ++by) {
      const int64_t b = by / H, y = by % H;
      for (const auto& L : ls) {
        const UpTap& ty = L.ty[static_cast<std::size_t>(y)];
        const float* m = L.map.data_ptr<float>() + b * L.h * L.w * C;
        addUpsampledRow(out + by * W * C, W, C, m + ty.i0 * L.w * C, m + ty.i1 * L.w * C, L.w, ty.l0, ty.l1,
                        L.tx.data(), blend.data());
      }
    }
  });
}

namespace {

// SELU of n floats in place, L at a time (the tail with scalar std::exp).
template <int L>
DLVINS_LANE_KERNEL void seluSpanImpl(float* p, int64_t n) {
  using V = typename Lanes<L>::F;
  constexpr float kAlpha = 1.6732632423543772848170429916717f, kScale = 1.0507009873554804934193349852946f;
  int64_t i = 0;
  for (; i + L <= n; i += L) {
    V x;
    std::memcpy(&x, p + i, sizeof(V));
    V e = x < 0.f ? x : V{} + 0.f;  // exp(min(x, 0))
    expNonPositive<L>(e);
    const V y = x > 0.f ? x * kScale : (e - 1.f) * (kScale * kAlpha);
    std::memcpy(p + i, &y, sizeof(V));
  }
  for (; i < n; ++i) p[i] = p[i] > 0.f ? p[i] * kScale : (std::exp(p[i]) - 1.f) * (kScale * kAlpha);
}
DLVINS_LANE_DISPATCH(seluSpan, (float* p, int64_t n), (p, n))

}  // namespace

torch::Tensor& seluInPlaceFast(torch::Tensor& x) {
  const bool dense = x.scalar_type() == torch::kFloat32 && fastKernels(x) &&
                     (x.is_contiguous() || x.is_contiguous(at::MemoryFormat::ChannelsLast));
  if (!dense) return at::selu_(x);
  float* p = x.data_ptr<float>();
  at::parallel_for(0, x.numel(), 1 << 16, [&](int64_t b, int64_t e) { seluSpan(p + b, e - b); });
  return x;
}

namespace {

// Pixels [x0, x0 + n) (n <= L NB) of one output row of a 3x3 convolution (see conv3x3RowImpl).
template <int L, int COUT, int NB>
inline __attribute__((always_inline)) void conv3x3Blocks(const float* in, int64_t cin, int64_t plane, int64_t wp,
                                                         int64_t x0, int64_t n, const float* w, const float* bias,
                                                         float* out, int64_t out_plane) {
  // L floats per GCC vector (one register of the target, vector_math.h). NB blocks of L pixels
  // share each broadcast weight: COUT * NB accumulators in registers.
  using V = typename Lanes<L>::F;
  V acc[COUT][NB];
  for (int o = 0; o < COUT; ++o)
    for (int j = 0; j < NB; ++j) acc[o][j] = V{} + bias[o];
  for (int64_t c = 0; c < cin; ++c)
    for (int ky = 0; ky < 3; ++ky) {
      const float* r = in + c * plane + ky * wp + x0;
      const float* wk = w + c * 9 + ky * 3;
      for (int kx = 0; kx < 3; ++kx) {
        V v[NB];
        for (int j = 0; j < NB; ++j) std::memcpy(&v[j], r + kx + j * L, sizeof(V));
        for (int o = 0; o < COUT; ++o) {
          const float wo = wk[o * cin * 9 + kx];
          for (int j = 0; j < NB; ++j) acc[o][j] += wo * v[j];
        }
      }
    }
  for (int o = 0; o < COUT; ++o)
    for (int j = 0; j < NB; ++j) {
      const int64_t xs = x0 + j * L, m = std::min<int64_t>(L, x0 + n - xs);
      if (m == L) {
        std::memcpy(out + o * out_plane + xs, &acc[o][j], sizeof(V));
      } else {
        float t[L];
        std::memcpy(t, &acc[o][j], sizeof(V));
        for (int64_t i = 0; i < m; ++i) out[o * out_plane + xs + i] = t[i];
      }
    }
}

// One output row of a 3x3 convolution over planar, zero-bordered inputs: `in` points at the
// padded row above the output row of channel 0 (planes `plane` apart, rows `wp` apart), `w` is
// [cout][cin][3][3], `out` the output row of channel 0 (planes `out_plane` apart). NB blocks of
// L pixels at a time, then single blocks (the last may read up to L + 2 floats past the row).
template <int L, int COUT, int NB>
inline __attribute__((always_inline)) void conv3x3RowImpl(const float* in, int64_t cin, int64_t plane, int64_t wp,
                                                          int64_t width, const float* w, const float* bias, float* out,
                                                          int64_t out_plane) {
  int64_t x0 = 0;
  for (; x0 + NB * L <= width; x0 += NB * L)
    conv3x3Blocks<L, COUT, NB>(in, cin, plane, wp, x0, NB * L, w, bias, out, out_plane);
  for (; x0 < width; x0 += L)
    conv3x3Blocks<L, COUT, 1>(in, cin, plane, wp, x0, std::min<int64_t>(L, width - x0), w, bias, out, out_plane);
}

template <int L>
DLVINS_LANE_KERNEL void conv3x3Row4Impl(const float* in, int64_t cin, int64_t plane, int64_t wp, int64_t width,
                                        const float* w, const float* bias, float* out, int64_t out_plane) {
  conv3x3RowImpl<L, 4, 2>(in, cin, plane, wp, width, w, bias, out, out_plane);
}
template <int L>
DLVINS_LANE_KERNEL void conv3x3Row1Impl(const float* in, int64_t cin, int64_t plane, int64_t wp, int64_t width,
                                        const float* w, const float* bias, float* out, int64_t out_plane) {
  conv3x3RowImpl<L, 1, 4>(in, cin, plane, wp, width, w, bias, out, out_plane);
}
DLVINS_LANE_DISPATCH(conv3x3Row4,
                     (const float* in, int64_t cin, int64_t plane, int64_t wp, int64_t width, const float* w,
                      const float* bias, float* out, int64_t out_plane),
                     (in, cin, plane, wp, width, w, bias, out, out_plane))
DLVINS_LANE_DISPATCH(conv3x3Row1,
                     (const float* in, int64_t cin, int64_t plane, int64_t wp, int64_t width, const float* w,
                      const float* bias, float* out, int64_t out_plane),
                     (in, cin, plane, wp, width, w, bias, out, out_plane))

}  // namespace

torch::Tensor smallConvStack(const torch::Tensor& x_in, const std::vector<const ConvUnit*>& convs) {
  TORCH_CHECK(!convs.empty(), "smallConvStack: no convolution");
  if (!fastKernels(x_in)) {
    torch::Tensor y = at::selu(x_in);
    for (std::size_t l = 0; l < convs.size(); ++l) {
      y = applyConv(y, *convs[l]);
      y = l + 1 == convs.size() ? at::sigmoid(y) : at::selu(y);
    }
    return y;
  }
  const auto x = x_in.to(torch::kFloat32).contiguous(at::MemoryFormat::ChannelsLast);
  const int64_t B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3);
  const int64_t wp = W + 2, plane = (H + 2) * wp, slack = 32;  // slack: the last block reads past a row
  // Zero-bordered planar buffer for c channels (interior written by the caller).
  const auto padded = [&](int64_t c) {
    auto t = torch::empty({c * plane + slack});
    float* p = t.data_ptr<float>();
    for (int64_t k = 0; k < c; ++k) {
      float* q = p + k * plane;
      std::fill(q, q + wp, 0.f);
      std::fill(q + (H + 1) * wp, q + (H + 2) * wp, 0.f);
      for (int64_t y = 1; y <= H; ++y) q[y * wp] = q[y * wp + W + 1] = 0.f;
    }
    std::fill(p + c * plane, p + c * plane + slack, 0.f);
    return t;
  };
  const int64_t o_last = convs.back()->weight.size(0);
  auto out = torch::empty({B, o_last, H, W});
  for (int64_t b = 0; b < B; ++b) {
    auto cur = padded(C);
    {
      const float* src = x.data_ptr<float>() + b * H * W * C;
      float* dst = cur.data_ptr<float>();
      at::parallel_for(0, H, 16, [&](int64_t y0, int64_t y1) {
        for (int64_t y = y0; y < y1; ++y)
          for (int64_t xx = 0; xx < W; ++xx)
            for (int64_t c = 0; c < C; ++c) dst[c * plane + (y + 1) * wp + xx + 1] = src[(y * W + xx) * C + c];
      });
    }
    seluInPlaceFast(cur);  // zero borders stay zero
    int64_t cin = C;
    for (std::size_t l = 0; l < convs.size(); ++l) {
      const ConvUnit& cu = *convs[l];
      const int64_t cout = cu.weight.size(0);
      TORCH_CHECK(cu.weight.size(1) == cin && cu.weight.size(2) == 3 && cu.weight.size(3) == 3 && cu.padding == 1,
                  "smallConvStack: 3x3, padding-1 convolutions chaining channel counts expected");
      const bool last = l + 1 == convs.size();
      torch::Tensor next = last ? out[b] : padded(cout);
      const float* in = cur.data_ptr<float>();
      float* o = next.data_ptr<float>();
      const int64_t out_plane = last ? H * W : plane;
      const float* w = cu.weight.data_ptr<float>();
      const float* bias = cu.bias.data_ptr<float>();
      at::parallel_for(0, H, 8, [&](int64_t y0, int64_t y1) {
        for (int64_t y = y0; y < y1; ++y) {
          const float* row_in = in + y * wp;  // padded row y = input row y - 1
          float* row_out = last ? o + y * W : o + (y + 1) * wp + 1;
          for (int64_t g = 0; g < cout; g += (cout - g >= 4 ? 4 : 1)) {
            if (cout - g >= 4)
              conv3x3Row4(row_in, cin, plane, wp, W, w + g * cin * 9, bias + g, row_out + g * out_plane, out_plane);
            else
              conv3x3Row1(row_in, cin, plane, wp, W, w + g * cin * 9, bias + g, row_out + g * out_plane, out_plane);
          }
        }
      });
      if (last)
        at::sigmoid_(next);
      else
        seluInPlaceFast(next);  // zero borders stay zero
      cur = next;
      cin = cout;
    }
  }
  return out;
}

namespace {

// simple_nms's element-wise steps on [i0, i1).
DLVINS_VECTOR_CLONES void nmsMaxMask(const float* s, const float* mx, float* mask, int64_t i0, int64_t i1) {
  for (int64_t i = i0; i < i1; ++i) mask[i] = s[i] == mx[i] ? 1.f : 0.f;
}

DLVINS_VECTOR_CLONES void nmsSuppress(const float* s, const float* dil, float* supp, int64_t i0, int64_t i1) {
  for (int64_t i = i0; i < i1; ++i) supp[i] = dil[i] > 0 ? 0.f : s[i];
}

DLVINS_VECTOR_CLONES void nmsAddMaxima(const float* dil, const float* supp, const float* mx, float* mask, int64_t i0,
                                       int64_t i1) {
  for (int64_t i = i0; i < i1; ++i) mask[i] = (dil[i] <= 0 && supp[i] == mx[i]) ? 1.f : mask[i];
}

DLVINS_VECTOR_CLONES void nmsKeep(const float* s, const float* mask, float* res, int64_t i0, int64_t i1) {
  for (int64_t i = i0; i < i1; ++i) res[i] = mask[i] > 0 ? s[i] : 0.f;
}

// simple_nms of one [h, w] plane `s` into `res`; `mx` .. `supp` are h * w scratch buffers. Every
// pass is split over the intra-op threads.
void nmsPlane(const float* s, float* res, int64_t h, int64_t w, int64_t radius, float* mx, float* tmp, float* mask,
              float* dil, float* supp) {
  const auto n = h * w;
  constexpr int64_t kGrain = 1 << 14;
  separableMaxFilter(s, mx, tmp, h, w, radius);
  at::parallel_for(0, n, kGrain, [&](int64_t i0, int64_t i1) { nmsMaxMask(s, mx, mask, i0, i1); });
  for (int it = 0; it < 2; ++it) {
    separableMaxFilter(mask, dil, tmp, h, w, radius);
    at::parallel_for(0, n, kGrain, [&](int64_t i0, int64_t i1) { nmsSuppress(s, dil, supp, i0, i1); });
    separableMaxFilter(supp, mx, tmp, h, w, radius);
    at::parallel_for(0, n, kGrain, [&](int64_t i0, int64_t i1) { nmsAddMaxima(dil, supp, mx, mask, i0, i1); });
  }
  at::parallel_for(0, n, kGrain, [&](int64_t i0, int64_t i1) { nmsKeep(s, mask, res, i0, i1); });
}

}  // namespace

torch::Tensor simpleNms(const torch::Tensor& scores_in, int radius) {
  TORCH_CHECK(scores_in.device().is_cpu(), "simpleNms: a CPU score map expected");
  const auto scores = scores_in.to(torch::kFloat32).contiguous();
  const int64_t h = scores.size(-2), w = scores.size(-1), planes = scores.numel() / std::max<int64_t>(h * w, 1);
  auto result = torch::empty_like(scores);
  std::vector<float> buf(static_cast<std::size_t>(5 * h * w));
  float* b = buf.data();
  const int64_t n = h * w;
  for (int64_t p = 0; p < planes; ++p)
    nmsPlane(scores.data_ptr<float>() + p * n, result.data_ptr<float>() + p * n, h, w, radius, b, b + n, b + 2 * n,
             b + 3 * n, b + 4 * n);
  return result;
}

torch::Tensor simpleNmsReference(const torch::Tensor& scores, int radius) {
  const int64_t k = 2 * radius + 1;
  const auto pool = [&](const torch::Tensor& t) { return at::max_pool2d(t, {k, k}, {1, 1}, {radius, radius}); };
  const auto zeros = at::zeros_like(scores);
  auto max_mask = scores == pool(scores);
  for (int i = 0; i < 2; ++i) {
    const auto supp_mask = pool(max_mask.to(scores.scalar_type())) > 0;
    const auto supp_scores = at::where(supp_mask, zeros, scores);
    const auto new_max_mask = supp_scores == pool(supp_scores);
    max_mask = max_mask.logical_or(new_max_mask.logical_and(supp_mask.logical_not()));
  }
  return at::where(max_mask, scores, zeros);
}

torch::Tensor sampleBilinear(const torch::Tensor& map, const torch::Tensor& xy) {
  const int64_t H = map.size(1), W = map.size(2), P = xy.size(0);
  const double sx = W > 1 ? 2.0 / static_cast<double>(W - 1) : 0.0;
  const double sy = H > 1 ? 2.0 / static_cast<double>(H - 1) : 0.0;
  const auto g = at::stack({xy.select(1, 0) * sx - 1.0, xy.select(1, 1) * sy - 1.0}, -1).view({1, 1, P, 2});
  const auto out = at::grid_sampler(map.unsqueeze(0), g.to(map.scalar_type()), 0, 0, true);  // [1, C, 1, P]
  return out.view({map.size(0), P}).t();
}

torch::Tensor pyramidFeatures(const torch::Tensor& x1, const std::vector<torch::Tensor>& levels,
                              const torch::Tensor& xy) {
  const int64_t q = x1.size(0), H = x1.size(1), W = x1.size(2);
  const auto xc = xy.select(1, 0).clamp(0, W - 1), yc = xy.select(1, 1).clamp(0, H - 1);
  const auto idx = yc * W + xc;
  torch::Tensor f1;
  if (x1.permute({1, 2, 0}).is_contiguous())
    f1 = x1.permute({1, 2, 0}).reshape({H * W, q}).index_select(0, idx);
  else
    f1 = x1.reshape({q, H * W}).index_select(1, idx).t();
  const auto pos = at::stack({xc, yc}, 1).to(torch::kFloat32);
  std::vector<torch::Tensor> parts = {f1};
  for (const auto& m : levels) {
    // Upsampling with align_corners=True reads the level at dst * (in - 1) / (out - 1).
    const double sx = W > 1 ? static_cast<double>(m.size(2) - 1) / static_cast<double>(W - 1) : 0.0;
    const double sy = H > 1 ? static_cast<double>(m.size(1) - 1) / static_cast<double>(H - 1) : 0.0;
    const auto src = at::stack({pos.select(1, 0) * sx, pos.select(1, 1) * sy}, 1);
    parts.push_back(sampleBilinear(m, src));
  }
  return at::cat(parts, 1);
}

}  // namespace dlvins::dnn
