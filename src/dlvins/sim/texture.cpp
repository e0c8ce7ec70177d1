#include "dlvins/sim/texture.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dlvins::sim {
namespace {

bool isPowerOfTwo(int n) { return n > 0 && (n & (n - 1)) == 0; }

void checkSize(int width, int height) {
  if (!isPowerOfTwo(width) || !isPowerOfTwo(height))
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
  std::vector<std::uint8_t> level0(texels.size());
  std::transform(texels.begin(), texels.end(), level0.begin(), toByte);
  *this = Texture(width, height, std::move(level0));
}

Texture::Texture(int width, int height, std::vector<std::uint8_t> level0) {
  checkSize(width, height);
  // Level sizes first, so the storage is allocated (and touched) once.
  std::size_t total = 0;
  for (int w = width, h = height;; w = std::max(1, w / 2), h = std::max(1, h / 2)) {
    Level level;
    level.width = w;
    level.height = h;
    level.mask_x = static_cast<std::uint32_t>(w - 1);
    level.mask_y = static_cast<std::uint32_t>(h - 1);
    level.scale_x = static_cast<float>(w) / static_cast<float>(width);
    level.scale_y = static_cast<float>(h) / static_cast<float>(height);
    level.offset = total;
    levels_.push_back(level);
    total += static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    if (w == 1 && h == 1) break;
  }
  level0.resize(total);
  texels_ = std::move(level0);
  for (std::size_t l = 1; l < levels_.size(); ++l) {
    const Level& src = levels_[l - 1];
    const Level& dst = levels_[l];
    const std::uint8_t* in = texels_.data() + src.offset;
    std::uint8_t* out = texels_.data() + dst.offset;
    const int sx = src.width / dst.width;  // 1 or 2
    const int sy = src.height / dst.height;
    const int n = sx * sy;
    for (int y = 0; y < dst.height; ++y) {
      for (int x = 0; x < dst.width; ++x) {
        int sum = 0;
        for (int j = 0; j < sy; ++j)
          for (int i = 0; i < sx; ++i)
            sum += in[static_cast<std::size_t>(y * sy + j) * static_cast<std::size_t>(src.width) +
                      static_cast<std::size_t>(x * sx + i)];
        out[static_cast<std::size_t>(y) * static_cast<std::size_t>(dst.width) + static_cast<std::size_t>(x)] =
            static_cast<std::uint8_t>((sum + n / 2) / n);
      }
    }
  }
  max_lod_ = static_cast<float>(levels_.size() - 1);
}

float Texture::texel(int level, int x, int y) const {
  const Level& l = levels_.at(static_cast<std::size_t>(level));
  const std::uint32_t xi = static_cast<std::uint32_t>(x) & l.mask_x;
  const std::uint32_t yi = static_cast<std::uint32_t>(y) & l.mask_y;
  return texels_[l.offset + static_cast<std::size_t>(yi) * static_cast<std::uint32_t>(l.width) + xi] / 255.0f;
}

Texture Texture::procedural(std::uint64_t seed, int size_log2, std::vector<float>* scratch) {
  if (size_log2 < 5 || size_log2 > 13) throw std::invalid_argument("Texture::procedural: size_log2 must be in [5, 13]");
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
  const float gain = static_cast<float>(0.12 / std);
  const float bias = static_cast<float>(0.5 - mean * 0.12 / std);
  for (std::size_t i = 0; i < count; ++i) cur[i] = cur[i] * gain + bias;

  std::vector<std::uint8_t> level0(static_cast<std::size_t>(size) * size);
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

  // Shapes of contrasting grey, coarse to fine, each scale covering ~22 % of the area: corners and
  // blobs at every distance. Alpha < 1 keeps the noise visible inside large shapes.
  Painter painter(level0.data(), size);
  for (int scale = size / 8; scale >= 6; scale /= 2) {
    const std::size_t shapes = static_cast<std::size_t>(0.22 * size * size / (static_cast<double>(scale) * scale));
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
  std::vector<std::uint8_t> level0(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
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
