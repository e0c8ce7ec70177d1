#include "dlvins/dnn/xfeat_stem.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <ATen/Parallel.h>

#include "dlvins/dnn/vector_clones.h"
#include "dlvins/dnn/vector_math.h"

namespace dlvins::dnn {
namespace {

// A de-interleaved row of logical width 2n (see the header): per channel `half` floats of odd
// columns, O[0] = column -1 (zero), O[1 + k] = column 2k + 1, then `half` floats of even ones,
// E[k] = column 2k, E[n] = column 2n (zero). The slack past n absorbs the last vector's lanes.
int64_t halfOf(int64_t n) { return (n + 31) / 32 * 32 + 32; }

// The kernels below run L pixels per vector (DLVINS_LANE_DISPATCH: 16 on AVX-512, 8 on AVX2, 4
// otherwise) and keep G output channels' accumulators in registers at a time: all of them with
// AVX-512's 32 registers, 4 (8 for the last layer) with the 16 of AVX2 / SSE.
template <int L, int COUT>
constexpr int kGroup = L == 16 ? COUT : (COUT < 4 ? COUT : 4);

// acc[o] += one 3x3 row of taps per input row and channel of output channel g + o, for L outputs:
// w0 p[k] + w1 p[k + half] + w2 p[k + 1] with p = rows[dy] + c cs + k0. With `half` the part
// length these are the stride-2 taps of de-interleaved rows (output k reads columns 2k - 1, 2k,
// 2k + 1: O[k], E[k], O[k + 1]).
template <int L, int CIN, int G>
inline __attribute__((always_inline)) void accumulateS2(const float* const* rows, int64_t cs, int64_t half, int64_t k0,
                                                        const float* w, int g, typename Lanes<L>::F* acc) {
  using V = typename Lanes<L>::F;
  for (int c = 0; c < CIN; ++c)
    for (int dy = 0; dy < 3; ++dy) {
      const float* op = rows[dy] + c * cs + k0;
      const float* ep = op + half;
      V o0, e0, o1;
      std::memcpy(&o0, op, sizeof(V));
      std::memcpy(&e0, ep, sizeof(V));
      std::memcpy(&o1, op + 1, sizeof(V));
      for (int o = 0; o < G; ++o) {
        const float* wk = w + ((g + o) * CIN + c) * 9 + dy * 3;
        acc[o] += wk[0] * o0;
        acc[o] += wk[1] * e0;
        acc[o] += wk[2] * o1;
      }
    }
}

// One output row of a 3x3 stride-1 convolution + bias + ReLU from and to de-interleaved rows of
// the same width (rows[dy]: input rows y - 1, y, y + 1; channels `cs` apart, parts `half` apart).
template <int L, int CIN, int COUT>
inline __attribute__((always_inline)) void convS1(const float* const* rows, int64_t cs, int64_t half, int64_t n,
                                                  const float* w, const float* b, float* out) {
  using V = typename Lanes<L>::F;
  constexpr int G = kGroup<L, COUT>;
  for (int64_t k0 = 0; k0 < n; k0 += L)
    for (int g = 0; g < COUT; g += G) {
      V ev[G], od[G];  // outputs 2k and 2k + 1, k = k0 .. k0 + L - 1
      for (int o = 0; o < G; ++o) ev[o] = od[o] = V{} + b[g + o];
      // Output 2k reads columns 2k - 1, 2k, 2k + 1: the stride-2 taps at k. Output 2k + 1 reads
      // 2k, 2k + 1, 2k + 2 = E[k], O[k + 1], E[k + 1]: the same taps starting in the even part,
      // with the odd part 1 - half floats on from there.
      accumulateS2<L, CIN, G>(rows, cs, half, k0, w, g, ev);
      accumulateS2<L, CIN, G>(rows, cs, 1 - half, half + k0, w, g, od);
      for (int o = 0; o < G; ++o) {
        const V z{};
        ev[o] = ev[o] > z ? ev[o] : z;
        od[o] = od[o] > z ? od[o] : z;
        std::memcpy(out + (g + o) * cs + half + k0, &ev[o], sizeof(V));
        std::memcpy(out + (g + o) * cs + 1 + k0, &od[o], sizeof(V));
      }
    }
  for (int o = 0; o < COUT; ++o) out[o * cs + half + n] = 0.0f;  // column 2n: padding again
}

// One output row of a 3x3 stride-2 convolution + bias + ReLU from de-interleaved rows (width 2n)
// to a de-interleaved row of width n (n / 2 per part): 2L outputs per step.
template <int L, int CIN, int COUT>
inline __attribute__((always_inline)) void convS2Deinterleaved(const float* const* rows, int64_t cs, int64_t half,
                                                               int64_t n, const float* w, const float* b, float* out,
                                                               int64_t out_cs, int64_t out_half) {
  using V = typename Lanes<L>::F;
  constexpr int G = kGroup<L, COUT>;
  for (int64_t k0 = 0; k0 < n; k0 += 2 * L)
    for (int g = 0; g < COUT; g += G) {
      V acc[2][G];  // outputs k0 .. k0 + L - 1 and k0 + L .. k0 + 2L - 1
      for (int j = 0; j < 2; ++j)
        for (int o = 0; o < G; ++o) acc[j][o] = V{} + b[g + o];
      for (int j = 0; j < 2; ++j) accumulateS2<L, CIN, G>(rows, cs, half, k0 + j * L, w, g, acc[j]);
      for (int o = 0; o < G; ++o) {
        float t[2 * L];
        const V z{};
        for (int j = 0; j < 2; ++j) {
          const V r = acc[j][o] > z ? acc[j][o] : z;
          std::memcpy(t + j * L, &r, sizeof(V));
        }
        float* oo = out + (g + o) * out_cs + 1 + k0 / 2;
        float* oe = out + (g + o) * out_cs + out_half + k0 / 2;
        for (int i = 0; i < L; ++i) {
          oe[i] = t[2 * i];
          oo[i] = t[2 * i + 1];
        }
      }
    }
  for (int o = 0; o < COUT; ++o) out[o * out_cs + out_half + n / 2] = 0.0f;
}

// One output row of block1's last layer (3x3 stride 2 + bias + ReLU) plus skip1 (w * avg + b)
// written channels-last (`out`: n pixels x COUT).
template <int L, int CIN, int COUT>
inline __attribute__((always_inline)) void convS2Skip(const float* const* rows, int64_t cs, int64_t half, int64_t n,
                                                      const float* w, const float* b, const float* avg, const float* sw,
                                                      const float* sb, float* out) {
  using V = typename Lanes<L>::F;
  constexpr int G = L == 16 ? 12 : 8;
  static_assert(COUT % G == 0);
  for (int64_t k0 = 0; k0 < n; k0 += L) {
    V a;
    std::memcpy(&a, avg + k0, sizeof(V));
    const int64_t m = std::min<int64_t>(L, n - k0);
    for (int g = 0; g < COUT; g += G) {
      V acc[G];
      for (int o = 0; o < G; ++o) acc[o] = V{} + b[g + o];
      accumulateS2<L, CIN, G>(rows, cs, half, k0, w, g, acc);
      float t[G * L];
      for (int o = 0; o < G; ++o) {
        const V z{};
        const V r = (acc[o] > z ? acc[o] : z) + (sw[g + o] * a + sb[g + o]);
        std::memcpy(t + o * L, &r, sizeof(V));
      }
      for (int64_t p = 0; p < m; ++p)
        for (int o = 0; o < G; ++o) out[(k0 + p) * COUT + g + o] = t[o * L + p];
    }
  }
}

template <int L>
DLVINS_LANE_KERNEL void stemLayer0Impl(const float* const* rows, int64_t cs, int64_t half, int64_t n, const float* w,
                                       const float* b, float* out) {
  convS1<L, 1, 4>(rows, cs, half, n, w, b, out);
}
template <int L>
DLVINS_LANE_KERNEL void stemLayer1Impl(const float* const* rows, int64_t cs, int64_t half, int64_t n, const float* w,
                                       const float* b, float* out, int64_t out_cs, int64_t out_half) {
  convS2Deinterleaved<L, 4, 8>(rows, cs, half, n, w, b, out, out_cs, out_half);
}
template <int L>
DLVINS_LANE_KERNEL void stemLayer2Impl(const float* const* rows, int64_t cs, int64_t half, int64_t n, const float* w,
                                       const float* b, float* out) {
  convS1<L, 8, 8>(rows, cs, half, n, w, b, out);
}
template <int L>
DLVINS_LANE_KERNEL void stemLayer3Impl(const float* const* rows, int64_t cs, int64_t half, int64_t n, const float* w,
                                       const float* b, const float* avg, const float* sw, const float* sb, float* out) {
  convS2Skip<L, 8, 24>(rows, cs, half, n, w, b, avg, sw, sb, out);
}

DLVINS_LANE_DISPATCH(stemLayer0,
                     (const float* const* rows, int64_t cs, int64_t half, int64_t n, const float* w, const float* b,
                      float* out),
                     (rows, cs, half, n, w, b, out))
DLVINS_LANE_DISPATCH(stemLayer1,
                     (const float* const* rows, int64_t cs, int64_t half, int64_t n, const float* w, const float* b,
                      float* out, int64_t out_cs, int64_t out_half),
                     (rows, cs, half, n, w, b, out, out_cs, out_half))
DLVINS_LANE_DISPATCH(stemLayer2,
                     (const float* const* rows, int64_t cs, int64_t half, int64_t n, const float* w, const float* b,
                      float* out),
                     (rows, cs, half, n, w, b, out))
DLVINS_LANE_DISPATCH(stemLayer3,
                     (const float* const* rows, int64_t cs, int64_t half, int64_t n, const float* w, const float* b,
                      const float* avg, const float* sw, const float* sb, float* out),
                     (rows, cs, half, n, w, b, avg, sw, sb, out))

// Image row (w floats) normalised, (v - mean) * rstd, into a de-interleaved one-channel row and,
// when `copy` is set, into `copy` (w floats).
DLVINS_VECTOR_CLONES void normaliseRow(const float* src, int64_t w, float mean, float rstd, int64_t half, float* dst,
                                       float* copy) {
  const int64_t n = w / 2;
  dst[0] = 0.0f;
  for (int64_t k = 0; k < n; ++k) {
    const float odd = (src[2 * k + 1] - mean) * rstd, even = (src[2 * k] - mean) * rstd;
    dst[1 + k] = odd;
    dst[half + k] = even;
  }
  dst[half + n] = 0.0f;
  if (copy)
    for (int64_t x = 0; x < w; ++x) copy[x] = (src[x] - mean) * rstd;
}

// AvgPool2d(4, 4) of normalised image rows 4r .. 4r + 3 (w floats each, `stride` apart): w / 4 values.
void poolRow(const float* src, int64_t stride, int64_t w, float mean, float rstd, float* dst) {
  for (int64_t k = 0; k < w / 4; ++k) {
    float s = 0.0f;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) s += (src[i * stride + 4 * k + j] - mean) * rstd;
    dst[k] = s * (1.0f / 16.0f);
  }
}

// Sum and sum of squares of n floats, in double: 16 independent partial sums (vectorisable
// without reassociating), then the tail.
DLVINS_VECTOR_CLONES void sumAndSquares(const float* p, int64_t n, double& sum, double& squares) {
  constexpr int kLanesD = 16;
  double s[kLanesD] = {}, q[kLanesD] = {};
  int64_t i = 0;
  for (; i + kLanesD <= n; i += kLanesD)
    for (int j = 0; j < kLanesD; ++j) {
      const double v = p[i + j];
      s[j] += v;
      q[j] += v * v;
    }
  double ts = 0.0, tq = 0.0;
  for (; i < n; ++i) {
    ts += p[i];
    tq += static_cast<double>(p[i]) * p[i];
  }
  for (int j = 0; j < kLanesD; ++j) {
    ts += s[j];
    tq += q[j];
  }
  sum = ts;
  squares = tq;
}

constexpr int kChannels[5] = {1, 4, 8, 8, 24};  // block1's channels, image to output

}  // namespace

XFeatStem::XFeatStem(const std::vector<std::pair<torch::Tensor, torch::Tensor>>& block1,
                     const torch::Tensor& skip_weight, const torch::Tensor& skip_bias) {
  if (block1.size() != 4) throw std::invalid_argument("XFeatStem: block1 has four convolutions");
  const auto copy = [](const torch::Tensor& t, std::vector<int64_t> shape, std::vector<float>& dst) {
    if (!t.defined() || t.sizes() != at::IntArrayRef(shape))
      throw std::invalid_argument("XFeatStem: unexpected weight shape");
    const auto c = t.to(torch::kCPU, torch::kFloat32).contiguous();
    dst.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  };
  for (int l = 0; l < 4; ++l) {
    copy(block1[static_cast<std::size_t>(l)].first, {kChannels[l + 1], kChannels[l], 3, 3}, w_[l]);
    copy(block1[static_cast<std::size_t>(l)].second, {kChannels[l + 1]}, b_[l]);
  }
  copy(skip_weight, {24, 1, 1, 1}, skip_w_);
  copy(skip_bias, {24}, skip_b_);
}

torch::Tensor XFeatStem::run(const torch::Tensor& x_in, torch::Tensor& normalized) {
  if (!x_in.defined() || x_in.dim() != 4 || x_in.size(1) != 1 || x_in.size(2) % 4 || x_in.size(3) % 4 ||
      x_in.size(2) < 4 || x_in.size(3) < 4)
    throw std::invalid_argument("XFeatStem: input must be [B, 1, H, W], H and W multiples of 4");
  const torch::Tensor x = x_in.to(torch::kCPU, torch::kFloat32).contiguous();
  const int64_t B = x.size(0), H = x.size(2), W = x.size(3);
  const int64_t H1 = H / 2, H3 = H / 4, W3 = W / 4;
  // Row geometry: the image and layer 0 at width W, layers 1 and 2 at W / 2.
  const int64_t n0 = W / 2, half0 = halfOf(n0), cs0 = 2 * half0;
  const int64_t n1 = W / 4, half1 = halfOf(n1), cs1 = 2 * half1;
  const int64_t in_row = cs0, l0_row = 4 * cs0, l1_row = 8 * cs1;  // floats per ring row

  if (!out_.defined() || out_.size(0) != B || out_.size(2) != H3 || out_.size(3) != W3)
    out_ = torch::empty({B, 24, H3, W3},
                        torch::TensorOptions(torch::kFloat32).memory_format(at::MemoryFormat::ChannelsLast));
  if (!normalized_.defined() || normalized_.sizes() != x.sizes())
    normalized_ = torch::empty(x.sizes(), torch::kFloat32);
  // A zero stand-in for a row of any ring (the widest is the image's 4-channel layer 0 or layer 1's 8).
  const std::size_t zero_size = static_cast<std::size_t>(std::max(l0_row, l1_row));
  if (zeros_.size() < zero_size) zeros_.assign(zero_size, 0.0f);

  // Bands of output rows: one per thread and image, at least 4 rows each.
  const int64_t bands = std::max<int64_t>(1, std::min<int64_t>(at::get_num_threads(), H3 / 4));
  const int64_t tasks = B * bands;
  if (static_cast<int64_t>(scratch_.size()) < tasks) scratch_.resize(static_cast<std::size_t>(tasks));
  for (int64_t t = 0; t < tasks; ++t) {
    auto& s = scratch_[static_cast<std::size_t>(t)];
    // value-initialised: the slack lanes are computed on (and discarded), never on garbage
    const auto fit = [](std::vector<float>& v, int64_t size) {
      if (static_cast<int64_t>(v.size()) != size) v.assign(static_cast<std::size_t>(size), 0.0f);
    };
    fit(s.in, 4 * in_row);
    fit(s.l0, 4 * l0_row);
    fit(s.l1, 4 * l1_row);
    fit(s.l2, 4 * l1_row);
    fit(s.avg, W3 + 16);  // the last vector reads past the row
  }

  const float* img_all = x.data_ptr<float>();
  float* out_all = out_.data_ptr<float>();
  float* norm_all = normalized_.data_ptr<float>();
  const float* zeros = zeros_.data();

  // InstanceNorm2d(1): each image's mean and biased variance, from partial sums over row blocks.
  const int64_t blocks = std::max<int64_t>(1, std::min<int64_t>(4 * at::get_num_threads(), H / 8));
  std::vector<double> partial(static_cast<std::size_t>(2 * B * blocks));
  at::parallel_for(0, B * blocks, 1, [&](int64_t i0, int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) {
      const int64_t b = i / blocks, k = i % blocks, y0 = k * H / blocks, y1 = (k + 1) * H / blocks;
      sumAndSquares(img_all + (b * H + y0) * W, (y1 - y0) * W, partial[static_cast<std::size_t>(2 * i)],
                    partial[static_cast<std::size_t>(2 * i + 1)]);
    }
  });
  std::vector<float> means(static_cast<std::size_t>(B)), rstds(static_cast<std::size_t>(B));
  for (int64_t b = 0; b < B; ++b) {
    double sum = 0.0, squares = 0.0;
    for (int64_t k = 0; k < blocks; ++k) {
      sum += partial[static_cast<std::size_t>(2 * (b * blocks + k))];
      squares += partial[static_cast<std::size_t>(2 * (b * blocks + k) + 1)];
    }
    const double count = static_cast<double>(H * W), mean = sum / count;
    const double var = std::max(0.0, squares / count - mean * mean);
    means[static_cast<std::size_t>(b)] = static_cast<float>(mean);
    rstds[static_cast<std::size_t>(b)] = static_cast<float>(1.0 / std::sqrt(var + 1e-5));  // nn.InstanceNorm2d's eps
  }
  at::parallel_for(0, tasks, 1, [&](int64_t t0, int64_t t1) {
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t b = t / bands, band = t % bands;
      const int64_t r0 = band * H3 / bands, r1 = (band + 1) * H3 / bands;
      const float* img = img_all + b * H * W;
      float* norm = norm_all + b * H * W;
      const float mean = means[static_cast<std::size_t>(b)], rstd = rstds[static_cast<std::size_t>(b)];
      float* out = out_all + b * H3 * W3 * 24;
      auto& s = scratch_[static_cast<std::size_t>(t)];
      // Row r of a map with `rows` rows in its ring; rows outside the map read as zeros.
      const auto rowOf = [&](const std::vector<float>& ring, int64_t row_size, int64_t r,
                             int64_t rows) -> const float* {
        return r < 0 || r >= rows ? zeros : ring.data() + (r & 3) * row_size;
      };
      // Rows r - 1, r and r + 1: what a 3x3 convolution of output row r (stride 1) reads.
      const auto around = [&](const std::vector<float>& ring, int64_t row_size, int64_t r, int64_t rows) {
        return std::array<const float*, 3>{rowOf(ring, row_size, r - 1, rows), rowOf(ring, row_size, r, rows),
                                           rowOf(ring, row_size, r + 1, rows)};
      };
      const auto slot = [](std::vector<float>& ring, int64_t row_size, int64_t r) {
        return ring.data() + (r & 3) * row_size;
      };
      // Next row to compute per map; the band starts a few rows early (its receptive field).
      int64_t next2 = std::max<int64_t>(0, 2 * r0 - 1);
      int64_t next1 = std::max<int64_t>(0, next2 - 1);
      int64_t next0 = std::max<int64_t>(0, 2 * next1 - 1);
      int64_t next_in = std::max<int64_t>(0, next0 - 1);
      const auto needIn = [&](int64_t r) {
        // The normalised copy of the band's own rows (4 r0 .. 4 r1 - 1; its halo rows are others').
        for (r = std::min(r, H - 1); next_in <= r; ++next_in)
          normaliseRow(img + next_in * W, W, mean, rstd, half0, slot(s.in, in_row, next_in),
                       next_in >= 4 * r0 && next_in < 4 * r1 ? norm + next_in * W : nullptr);
      };
      const auto need0 = [&](int64_t r) {
        for (r = std::min(r, H - 1); next0 <= r; ++next0) {
          needIn(next0 + 1);
          stemLayer0(around(s.in, in_row, next0, H).data(), cs0, half0, n0, w_[0].data(), b_[0].data(),
                     slot(s.l0, l0_row, next0));
        }
      };
      const auto need1 = [&](int64_t r) {
        for (r = std::min(r, H1 - 1); next1 <= r; ++next1) {
          const int64_t c = 2 * next1;
          need0(c + 1);
          stemLayer1(around(s.l0, l0_row, c, H).data(), cs0, half0, n0, w_[1].data(), b_[1].data(),
                     slot(s.l1, l1_row, next1), cs1, half1);
        }
      };
      const auto need2 = [&](int64_t r) {
        for (r = std::min(r, H1 - 1); next2 <= r; ++next2) {
          need1(next2 + 1);
          stemLayer2(around(s.l1, l1_row, next2, H1).data(), cs1, half1, n1, w_[2].data(), b_[2].data(),
                     slot(s.l2, l1_row, next2));
        }
      };
      for (int64_t r = r0; r < r1; ++r) {
        need2(2 * r + 1);
        poolRow(img + 4 * r * W, W, W, mean, rstd, s.avg.data());
        stemLayer3(around(s.l2, l1_row, 2 * r, H1).data(), cs1, half1, n1, w_[3].data(), b_[3].data(), s.avg.data(),
                   skip_w_.data(), skip_b_.data(), out + r * W3 * 24);
      }
    }
  });
  normalized = normalized_;
  return out_;
}

}  // namespace dlvins::dnn
