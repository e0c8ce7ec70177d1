#include "dlvins/sim/texture.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dlvins::sim {
namespace {

bool isPowerOfTwo(int n) { return n > 0 && (n & (n - 1)) == 0; }

/// Texels of a mip pyramid whose sides both halve until the shorter one is 1.
std::size_t pyramidSize(int width, int height) {
  std::size_t total = 0;
  for (int w = width, h = height;; w /= 2, h /= 2) {
    total += static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    if (w == 1 || h == 1) break;
  }
  return total;
}

void checkSize(int width, int height) {
  if (!isPowerOfTwo(width) || !isPowerOfTwo(height) || static_cast<long long>(width) * height > (1ll << 22))
    throw std::invalid_argument("Texture: width and height must be powers of two, got " + std::to_string(width) +
                                " x " + std::to_string(height));
}

/// SplitMix64: tiny, fast and portable (the same stream on every standard library).
class SplitMix {
 public:
  explicit SplitMix(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  float uniform() { return static_cast<float>(next() >> 40) * (1.0f / 16777216.0f); }
  float uniform(float lo, float hi) { return lo + (hi - lo) * uniform(); }

 private:
  std::uint64_t state_;
};

std::uint8_t toByte(float v) {
  const float c = std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f;
  return static_cast<std::uint8_t>(c);
}

/// 2x upsampling of a wrapping res x res grid with the (1/4, 3/4) kernel of linear interpolation at
/// half-texel offsets; repeated, it converges to a smooth (B-spline) interpolation of the coarse grid.
void upsample2(const float* in, int res, float* out) {
  const int mask = res - 1;
  const int out_res = 2 * res;
  for (int y = 0; y < out_res; ++y) {
    const int iy = y >> 1;
    const int ny = (y & 1) ? ((iy + 1) & mask) : ((iy - 1) & mask);
    const float* r0 = in + static_cast<std::size_t>(iy) * res;
    const float* r1 = in + static_cast<std::size_t>(ny) * res;
    float* o = out + static_cast<std::size_t>(y) * out_res;
    for (int x = 0; x < out_res; ++x) {
      const int ix = x >> 1;
      const int nx = (x & 1) ? ((ix + 1) & mask) : ((ix - 1) & mask);
      o[x] = 0.5625f * r0[ix] + 0.1875f * (r0[nx] + r1[ix]) + 0.0625f * r1[nx];
    }
  }
}

/// Blends `grey` into the texels of a wrapping rectangle or disc (alpha in 1/256 units).
class Painter {
 public:
  Painter(std::uint8_t* texels, int size) : texels_(texels), size_(size), mask_(size - 1) {}

  std::uint8_t at(int x, int y) const { return texels_[index(x, y)]; }

  void rectangle(int x0, int y0, int w, int h, int grey, int alpha) {
    for (int y = y0; y < y0 + h; ++y) span(x0, x0 + w, y, grey, alpha);
  }

  void disc(int cx, int cy, float radius, int grey, int alpha) {
    const int r = static_cast<int>(std::ceil(radius));
    for (int dy = -r; dy <= r; ++dy) {
      const float h2 = radius * radius - static_cast<float>(dy * dy);
      if (h2 < 0.0f) continue;
      const int half = static_cast<int>(std::sqrt(h2));
      span(cx - half, cx + half + 1, cy + dy, grey, alpha);
    }
  }

 private:
  std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y & mask_) * static_cast<std::size_t>(size_) + static_cast<std::size_t>(x & mask_);
  }
  void span(int x0, int x1, int y, int grey, int alpha) {
    std::uint8_t* row = texels_ + static_cast<std::size_t>(y & mask_) * static_cast<std::size_t>(size_);
    for (int x = x0; x < x1; ++x) {
      std::uint8_t& t = row[x & mask_];
      t = static_cast<std::uint8_t>((t * (256 - alpha) + grey * alpha) >> 8);
    }
  }

  std::uint8_t* texels_;
  int size_;
  int mask_;
};

}  // namespace

Texture::Texture(int width, int height, const std::vector<float>& texels) {
  checkSize(width, height);
  if (texels.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height))
    throw std::invalid_argument("Texture: texel count does not match width x height");
  std::vector<std::uint8_t> level0(pyramidSize(width, height));
  std::transform(texels.begin(), texels.end(), level0.begin(), toByte);
  *this = Texture(width, height, std::move(level0));
}

Texture::Texture(int width, int height, std::vector<std::uint8_t> level0) {
  checkSize(width, height);
  // Level sizes first, so the storage is allocated (and touched) once. Both sides halve at every
  // level (the SIMD sampler relies on it), so the pyramid stops when the shorter side is 1.
  std::size_t total = 0;
  for (int w = width, h = height, l = 0;; w /= 2, h /= 2, ++l) {
    Level level;
    level.width = w;
    level.height = h;
    level.mask_x = static_cast<std::uint32_t>(w - 1);
    level.mask_y = static_cast<std::uint32_t>(h - 1);
    level.scale = std::ldexp(1.0f, -l);
    level.offset = total;
    levels_.push_back(level);
    total += static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    if (w == 1 || h == 1) break;
  }
  if (level0.size() < static_cast<std::size_t>(width) * static_cast<std::size_t>(height))
    throw std::invalid_argument("Texture: fewer texels than width x height");
  level0.resize(total);  // no reallocation when the caller allocated the pyramid already
  texels_ = std::move(level0);
  for (std::size_t l = 1; l < levels_.size(); ++l) {
    const Level& src = levels_[l - 1];
    const Level& dst = levels_[l];
    const std::uint8_t* in = texels_.data() + src.offset;
    std::uint8_t* out = texels_.data() + dst.offset;
    const std::size_t sw = static_cast<std::size_t>(src.width);
    for (int y = 0; y < dst.height; ++y) {
      const std::uint8_t* r0 = in + static_cast<std::size_t>(2 * y) * sw;
      const std::uint8_t* r1 = r0 + sw;
      std::uint8_t* o = out + static_cast<std::size_t>(y) * static_cast<std::size_t>(dst.width);
      for (int x = 0; x < dst.width; ++x)
        o[x] = static_cast<std::uint8_t>((r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1] + 2) / 4);
    }
  }
  max_lod_ = static_cast<float>(levels_.size() - 1);
}

float Texture::mean() const {
  const Level& l = levels_.back();
  double sum = 0.0;
  for (std::size_t i = 0; i < static_cast<std::size_t>(l.width) * static_cast<std::size_t>(l.height); ++i)
    sum += texels_[l.offset + i];
  return static_cast<float>(sum / (255.0 * l.width * l.height));
}

float Texture::texel(int level, int x, int y) const {
  const Level& l = levels_.at(static_cast<std::size_t>(level));
  const std::uint32_t xi = static_cast<std::uint32_t>(x) & l.mask_x;
  const std::uint32_t yi = static_cast<std::uint32_t>(y) & l.mask_y;
  return texels_[l.offset + static_cast<std::size_t>(yi) * static_cast<std::uint32_t>(l.width) + xi] / 255.0f;
}

void Texture::sampleBatch(const float* u, const float* v, const float* footprint, int n, float* out) const {
  int i = 0;
#if defined(__SSE2__)
  // Same arithmetic as sample(), four points at a time. Level parameters are computed, not looked
  // up: scale 2^-l from the exponent bits, sizes W * 2^-l, offsets sum_k<l W H 4^-k = 4 (W H - w h) / 3
  // (all exact in float since the storage has < 2^24 texels); only the texel reads are scalar.
  const __m128 one = _mm_set1_ps(1.0f);
  const __m128 half = _mm_set1_ps(0.5f);
  const __m128 max_lod = _mm_set1_ps(max_lod_);
  const __m128 width = _mm_set1_ps(static_cast<float>(levels_.front().width));
  const __m128 height = _mm_set1_ps(static_cast<float>(levels_.front().height));
  const __m128 area4 =
      _mm_set1_ps(4.0f * static_cast<float>(levels_.front().width) * static_cast<float>(levels_.front().height));
  const __m128 four = _mm_set1_ps(4.0f);
  const __m128 three = _mm_set1_ps(3.0f);
  const __m128 inv255 = _mm_set1_ps(1.0f / 255.0f);
  const __m128i one_i = _mm_set1_epi32(1);
  const std::uint8_t* texels = texels_.data();
  alignas(16) std::int32_t index[16];
  alignas(16) std::int32_t value[16];

  auto floorPs = [&](__m128 x) {
    const __m128 t = _mm_cvtepi32_ps(_mm_cvttps_epi32(x));
    return _mm_sub_ps(t, _mm_and_ps(_mm_cmpgt_ps(t, x), one));
  };
  auto bilinear4 = [&](__m128i level, __m128 uu, __m128 vv) {
    const __m128 scale = _mm_castsi128_ps(_mm_slli_epi32(_mm_sub_epi32(_mm_set1_epi32(127), level), 23));
    const __m128 w = _mm_mul_ps(width, scale);
    const __m128 h = _mm_mul_ps(height, scale);
    const __m128 offset = _mm_div_ps(_mm_sub_ps(area4, _mm_mul_ps(four, _mm_mul_ps(w, h))), three);
    const __m128 x = _mm_sub_ps(_mm_mul_ps(uu, scale), half);
    const __m128 y = _mm_sub_ps(_mm_mul_ps(vv, scale), half);
    const __m128 x0 = floorPs(x);
    const __m128 y0 = floorPs(y);
    const __m128 fx = _mm_sub_ps(x, x0);
    const __m128 fy = _mm_sub_ps(y, y0);
    const __m128i mask_x = _mm_sub_epi32(_mm_cvttps_epi32(w), one_i);
    const __m128i mask_y = _mm_sub_epi32(_mm_cvttps_epi32(h), one_i);
    const __m128i xi = _mm_cvttps_epi32(x0);
    const __m128i yi = _mm_cvttps_epi32(y0);
    const __m128i xa = _mm_and_si128(xi, mask_x);
    const __m128i xb = _mm_and_si128(_mm_add_epi32(xi, one_i), mask_x);
    const __m128 ya = _mm_cvtepi32_ps(_mm_and_si128(yi, mask_y));
    const __m128 yb = _mm_cvtepi32_ps(_mm_and_si128(_mm_add_epi32(yi, one_i), mask_y));
    const __m128i row_a = _mm_cvttps_epi32(_mm_add_ps(offset, _mm_mul_ps(ya, w)));
    const __m128i row_b = _mm_cvttps_epi32(_mm_add_ps(offset, _mm_mul_ps(yb, w)));
    _mm_store_si128(reinterpret_cast<__m128i*>(index + 0), _mm_add_epi32(row_a, xa));
    _mm_store_si128(reinterpret_cast<__m128i*>(index + 4), _mm_add_epi32(row_a, xb));
    _mm_store_si128(reinterpret_cast<__m128i*>(index + 8), _mm_add_epi32(row_b, xa));
    _mm_store_si128(reinterpret_cast<__m128i*>(index + 12), _mm_add_epi32(row_b, xb));
    for (int k = 0; k < 16; ++k) value[k] = texels[index[k]];
    const __m128 t00 = _mm_cvtepi32_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(value + 0)));
    const __m128 t01 = _mm_cvtepi32_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(value + 4)));
    const __m128 t10 = _mm_cvtepi32_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(value + 8)));
    const __m128 t11 = _mm_cvtepi32_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(value + 12)));
    const __m128 top = _mm_add_ps(t00, _mm_mul_ps(fx, _mm_sub_ps(t01, t00)));
    const __m128 bottom = _mm_add_ps(t10, _mm_mul_ps(fx, _mm_sub_ps(t11, t10)));
    return _mm_mul_ps(_mm_add_ps(top, _mm_mul_ps(fy, _mm_sub_ps(bottom, top))), inv255);
  };

  for (; i + 4 <= n; i += 4) {
    const __m128 fp = _mm_loadu_ps(footprint + i);
    const __m128i bits = _mm_castps_si128(fp);
    const __m128 exponent = _mm_cvtepi32_ps(_mm_sub_epi32(_mm_srli_epi32(bits, 23), _mm_set1_epi32(127)));
    const __m128 mantissa =
        _mm_castsi128_ps(_mm_or_si128(_mm_and_si128(bits, _mm_set1_epi32(0x007FFFFF)), _mm_set1_epi32(0x3F800000)));
    __m128 lod = _mm_add_ps(exponent, _mm_sub_ps(mantissa, one));
    lod = _mm_and_ps(lod, _mm_cmpgt_ps(fp, one));  // 0 where footprint <= 1
    lod = _mm_min_ps(lod, max_lod);
    const __m128i l0 = _mm_cvttps_epi32(lod);
    const __m128 l0f = _mm_cvtepi32_ps(l0);
    const __m128 frac = _mm_sub_ps(lod, l0f);
    const __m128i l1 = _mm_cvttps_epi32(_mm_min_ps(_mm_add_ps(l0f, one), max_lod));
    const __m128 uu = _mm_loadu_ps(u + i);
    const __m128 vv = _mm_loadu_ps(v + i);
    const __m128 a = bilinear4(l0, uu, vv);
    const __m128 b = bilinear4(l1, uu, vv);
    _mm_storeu_ps(out + i, _mm_add_ps(a, _mm_mul_ps(frac, _mm_sub_ps(b, a))));
  }
#endif
  for (; i < n; ++i) out[i] = sample(u[i], v[i], footprint[i]);
}

Texture Texture::procedural(std::uint64_t seed, int size_log2, std::vector<float>* scratch) {
  if (size_log2 < 5 || size_log2 > 11) throw std::invalid_argument("Texture::procedural: size_log2 must be in [5, 11]");
  const int size = 1 << size_log2;
  SplitMix rng(seed * 0x2545F4914F6CDD1Dull + 0x1234567ull);

  // Value noise by a cascade of 2x upsamplings from a 4 x 4 grid, adding white noise at each
  // resolution whose cells are >= 2 texels (amplitude ~ cell^0.5: more contrast at coarse scales).
  // The cascade stops at size/2 in float; the last step writes bytes (saves touching a big buffer).
  const int half = size / 2;
  std::vector<float> local;
  std::vector<float>& buf = scratch ? *scratch : local;
  const std::size_t need = static_cast<std::size_t>(half) * half * 2;  // two ping-pong grids
  if (buf.size() < need) buf.resize(need);
  float* cur = buf.data();
  float* next = buf.data() + static_cast<std::size_t>(half) * half;
  int res = 4;
  auto amplitude = [&](int r) { return std::sqrt(static_cast<float>(size / r)); };
  for (int i = 0; i < res * res; ++i) cur[i] = amplitude(res) * (2.0f * rng.uniform() - 1.0f);
  while (res < half) {
    upsample2(cur, res, next);
    std::swap(cur, next);
    res *= 2;
    const float a = amplitude(res);
    for (std::size_t i = 0; i < static_cast<std::size_t>(res) * res; ++i) cur[i] += a * (2.0f * rng.uniform() - 1.0f);
  }
  double sum = 0.0, sum2 = 0.0;
  const std::size_t count = static_cast<std::size_t>(half) * half;
  for (std::size_t i = 0; i < count; ++i) {
    sum += cur[i];
    sum2 += static_cast<double>(cur[i]) * cur[i];
  }
  const double mean = sum / static_cast<double>(count);
  const double std = std::sqrt(std::max(1e-12, sum2 / static_cast<double>(count) - mean * mean));
  // Each texture has its own brightness, contrast and shape density, so surfaces differ.
  const double target_mean = rng.uniform(0.35f, 0.65f);
  const double target_std = rng.uniform(0.08f, 0.15f);
  const float coverage = rng.uniform(0.12f, 0.30f);
  const float gain = static_cast<float>(target_std / std);
  const float bias = static_cast<float>(target_mean - mean * target_std / std);
  for (std::size_t i = 0; i < count; ++i) cur[i] = cur[i] * gain + bias;

  std::vector<std::uint8_t> level0(pyramidSize(size, size));  // room for the mip levels: no copy later
  {
    const int mask = half - 1;
    for (int y = 0; y < size; ++y) {
      const int iy = y >> 1;
      const int ny = (y & 1) ? ((iy + 1) & mask) : ((iy - 1) & mask);
      const float* r0 = cur + static_cast<std::size_t>(iy) * half;
      const float* r1 = cur + static_cast<std::size_t>(ny) * half;
      std::uint8_t* o = level0.data() + static_cast<std::size_t>(y) * size;
      for (int x = 0; x < size; ++x) {
        const int ix = x >> 1;
        const int nx = (x & 1) ? ((ix + 1) & mask) : ((ix - 1) & mask);
        o[x] = toByte(0.5625f * r0[ix] + 0.1875f * (r0[nx] + r1[ix]) + 0.0625f * r1[nx]);
      }
    }
  }

  // Shapes of contrasting grey, coarse to fine, each scale covering 12-30 % of the area: corners and
  // blobs at every distance. Alpha < 1 keeps the noise visible inside large shapes.
  Painter painter(level0.data(), size);
  for (int scale = size / 8; scale >= 6; scale /= 2) {
    const std::size_t shapes = static_cast<std::size_t>(coverage * size * size / (static_cast<double>(scale) * scale));
    for (std::size_t k = 0; k < shapes; ++k) {
      const int x = static_cast<int>(rng.next() >> 40) & (size - 1);
      const int y = static_cast<int>(rng.next() >> 40) & (size - 1);
      const bool dark = painter.at(x, y) >= 128;
      const int grey = static_cast<int>(dark ? rng.uniform(15.0f, 105.0f) : rng.uniform(150.0f, 240.0f));
      const int alpha = static_cast<int>(rng.uniform(180.0f, 235.0f));
      if (rng.uniform() < 0.3f) {
        painter.disc(x, y, static_cast<float>(scale) * rng.uniform(0.3f, 0.8f), grey, alpha);
      } else {
        const int w = std::max(2, static_cast<int>(static_cast<float>(scale) * rng.uniform(0.5f, 1.6f)));
        const int h = std::max(2, static_cast<int>(static_cast<float>(scale) * rng.uniform(0.5f, 1.6f)));
        painter.rectangle(x - w / 2, y - h / 2, w, h, grey, alpha);
      }
    }
  }
  return Texture(size, size, std::move(level0));
}

Texture Texture::fromImage(const Image8U& gray, int width, int height) {
  checkSize(width, height);
  if (gray.width <= 0 || gray.height <= 0 || gray.channels != 1 ||
      gray.pixels.size() != static_cast<std::size_t>(gray.width) * static_cast<std::size_t>(gray.height))
    throw std::invalid_argument("Texture::fromImage: expected a non-empty 1-channel image");
  std::vector<std::uint8_t> level0(pyramidSize(width, height));
  const float sx = static_cast<float>(gray.width) / static_cast<float>(width);
  const float sy = static_cast<float>(gray.height) / static_cast<float>(height);
  for (int y = 0; y < height; ++y) {
    const float fy = std::clamp((static_cast<float>(y) + 0.5f) * sy - 0.5f, 0.0f, static_cast<float>(gray.height - 1));
    const int y0 = static_cast<int>(fy);
    const int y1 = std::min(y0 + 1, gray.height - 1);
    const float wy = fy - static_cast<float>(y0);
    for (int x = 0; x < width; ++x) {
      const float fx = std::clamp((static_cast<float>(x) + 0.5f) * sx - 0.5f, 0.0f, static_cast<float>(gray.width - 1));
      const int x0 = static_cast<int>(fx);
      const int x1 = std::min(x0 + 1, gray.width - 1);
      const float wx = fx - static_cast<float>(x0);
      const float top = gray.at(x0, y0) + wx * static_cast<float>(gray.at(x1, y0) - gray.at(x0, y0));
      const float bottom = gray.at(x0, y1) + wx * static_cast<float>(gray.at(x1, y1) - gray.at(x0, y1));
      level0[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)] =
          static_cast<std::uint8_t>(std::clamp(top + wy * (bottom - top) + 0.5f, 0.0f, 255.0f));
    }
  }
  return Texture(width, height, std::move(level0));
}

}  // namespace dlvins::sim
