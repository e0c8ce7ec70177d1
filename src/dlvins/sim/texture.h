#pragma once
/// \file
/// A tiling grey texture with its mip pyramid, sampled with trilinear filtering so that distant or
/// grazing surfaces render to their local mean instead of aliasing (corners must not flicker).

#include <bit>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dlvins/core/image.h"

namespace dlvins::sim {

/// Grey texture that repeats in both directions. Texel coordinates are in level-0 texels: texel
/// (i, j) covers [i, i + 1) x [j, j + 1), so its centre is at (i + 0.5, j + 0.5); values in [0, 1].
class Texture {
 public:
  /// From level-0 texels (row-major, values in [0, 1], clamped). Width and height must be powers of
  /// two with width * height <= 2^22 (std::invalid_argument otherwise). Builds the mip pyramid by
  /// 2x2 box averaging, down to a side of one texel.
  Texture(int width, int height, const std::vector<float>& texels);

  /// Multi-scale procedural pattern, deterministic for `seed`: value noise over octaves from
  /// width/8 down to 2 texels, with rectangles and discs of contrasting grey painted at sizes from
  /// width/8 down to 6 texels, so that it has corners at every scale. Square, 2^size_log2 texels
  /// (size_log2 in [5, 11]). `scratch`, when given, is a reusable work buffer (touching fresh memory
  /// is slow; pass the same one when making several textures).
  static Texture procedural(std::uint64_t seed, int size_log2, std::vector<float>* scratch = nullptr);

  /// A photograph resampled (bilinear) to width x height texels (powers of two); it tiles with
  /// seams, which are just more edges.
  static Texture fromImage(const Image8U& gray, int width, int height);

  int width() const { return levels_.front().width; }
  int height() const { return levels_.front().height; }
  int levels() const { return static_cast<int>(levels_.size()); }
  /// Mean of all texels (from the coarsest mip level).
  float mean() const;
  /// Texel (x, y) of mip `level`, coordinates wrapped.
  float texel(int level, int x, int y) const;

  /// Trilinear sample at level-0 texel coordinates (u, v). `footprint` is the pixel's extent on the
  /// surface in level-0 texels: the mip level is log2(footprint) (0 when <= 1: bilinear, so a
  /// footprint of 0 gives the point-sampled value), at most levels() - 1.
  float sample(float u, float v, float footprint) const {
    float lod = footprint > 1.0f ? log2Approx(footprint) : 0.0f;
    if (lod > max_lod_) lod = max_lod_;
    const int l0 = static_cast<int>(lod);
    const float f = lod - static_cast<float>(l0);
    const int l1 = l0 + 1 < levels() ? l0 + 1 : l0;
    const float a = bilinear(levels_[static_cast<std::size_t>(l0)], u, v);
    const float b = bilinear(levels_[static_cast<std::size_t>(l1)], u, v);
    return a + f * (b - a);
  }

  /// sample() for n points at once (SIMD where available, bit-identical to sample()).
  void sampleBatch(const float* u, const float* v, const float* footprint, int n, float* out) const;

 private:
  struct Level {
    int width = 0;
    int height = 0;
    std::uint32_t mask_x = 0;
    std::uint32_t mask_y = 0;
    float scale = 1.0f;      ///< level texels per level-0 texel: 2^-level
    std::size_t offset = 0;  ///< into texels_
  };

  Texture(int width, int height, std::vector<std::uint8_t> level0);

  /// Piecewise-linear log2 (exact at powers of two, continuous, monotonic, error < 0.09) for x >= 1.
  static float log2Approx(float x) {
    const std::uint32_t bits = std::bit_cast<std::uint32_t>(x);
    const float mantissa = std::bit_cast<float>((bits & 0x007FFFFFu) | 0x3F800000u);
    return static_cast<float>(static_cast<int>(bits >> 23) - 127) + (mantissa - 1.0f);
  }

  static int floorToInt(float x) {
    const int i = static_cast<int>(x);
    return i - (x < static_cast<float>(i) ? 1 : 0);
  }

  float bilinear(const Level& level, float u, float v) const {
    const float x = u * level.scale - 0.5f;
    const float y = v * level.scale - 0.5f;
    const int x0 = floorToInt(x);
    const int y0 = floorToInt(y);
    const float fx = x - static_cast<float>(x0);
    const float fy = y - static_cast<float>(y0);
    const std::uint32_t xa = static_cast<std::uint32_t>(x0) & level.mask_x;
    const std::uint32_t xb = static_cast<std::uint32_t>(x0 + 1) & level.mask_x;
    const std::uint32_t ya = static_cast<std::uint32_t>(y0) & level.mask_y;
    const std::uint32_t yb = static_cast<std::uint32_t>(y0 + 1) & level.mask_y;
    const std::uint8_t* base = texels_.data() + level.offset;
    const std::uint8_t* row0 = base + static_cast<std::size_t>(ya) * static_cast<std::uint32_t>(level.width);
    const std::uint8_t* row1 = base + static_cast<std::size_t>(yb) * static_cast<std::uint32_t>(level.width);
    const float t00 = row0[xa], t01 = row0[xb], t10 = row1[xa], t11 = row1[xb];
    const float top = t00 + fx * (t01 - t00);
    const float bottom = t10 + fx * (t11 - t10);
    return (top + fy * (bottom - top)) * (1.0f / 255.0f);
  }

  std::vector<std::uint8_t> texels_;  ///< all levels, finest first
  std::vector<Level> levels_;
  float max_lod_ = 0.0f;
};

}  // namespace dlvins::sim
