#include "dlvins/io/png_decoder.h"

#include <cstring>
#include <memory>
#include <vector>

#include <fmt/format.h>
#include <libdeflate.h>

#include "dlvins/core/error.h"

namespace dlvins::io {

namespace {

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

/// Per thread: the decompressor and the buffers (allocated once, reused frame after frame).
struct Scratch {
  std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> inflater{libdeflate_alloc_decompressor()};
  std::vector<std::uint8_t> zlib;      ///< the IDAT chunks' data, concatenated
  std::vector<std::uint8_t> filtered;  ///< the inflated rows, each with its filter byte
};

Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

int paeth(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

}  // namespace

std::optional<Image8U> decodeGray8Png(const std::uint8_t* data, std::size_t size, const std::string& what) {
  static constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (size < 8 || std::memcmp(data, kSignature, 8) != 0) return std::nullopt;
  const auto damaged = [&](const std::string& why) { return InputError(fmt::format("{}: damaged PNG: {}", what, why)); };
  Scratch& s = scratch();
  if (!s.inflater) throw std::bad_alloc();
  s.zlib.clear();
  std::uint32_t width = 0, height = 0;
  bool header = false, end = false;
  std::size_t at = 8;
  while (!end) {
    if (size - at < 12) throw damaged("truncated (no IEND chunk)");
    const std::uint32_t length = be32(data + at);
    const std::uint8_t* type = data + at + 4;
    if (length > size - at - 12) throw damaged(fmt::format("chunk at byte {} runs past the end of the file", at));
    const std::uint8_t* body = type + 4;
    const std::uint32_t crc = be32(body + length);
    if (libdeflate_crc32(0, type, length + 4) != crc)
      throw damaged(fmt::format("CRC mismatch in the {} chunk at byte {}", std::string(type, type + 4), at));
    if (std::memcmp(type, "IHDR", 4) == 0) {
      if (length != 13) throw damaged("IHDR chunk of the wrong length");
      width = be32(body);
      height = be32(body + 4);
      const int depth = body[8], colour = body[9], interlace = body[12];
      // Only 8-bit grey, not interlaced: anything else goes to OpenCV.
      if (depth != 8 || colour != 0 || interlace != 0) return std::nullopt;
      if (body[10] != 0 || body[11] != 0) throw damaged("unknown compression or filter method");
      if (width == 0 || height == 0 || width > (1u << 16) || height > (1u << 16))
        throw damaged(fmt::format("image size {}x{}", width, height));
      header = true;
    } else if (std::memcmp(type, "IDAT", 4) == 0) {
      if (!header) throw damaged("IDAT before IHDR");
      s.zlib.insert(s.zlib.end(), body, body + length);
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      end = true;
    } else if (!(type[0] & 0x20)) {
      // A critical chunk this decoder does not know (ancillary ones, lower-case first letter, are skipped).
      return std::nullopt;
    }
    at += 12 + length;
  }
  if (!header) throw damaged("no IHDR chunk");
  const std::size_t stride = width + 1;  // a filter byte, then the row
  s.filtered.resize(stride * height);
  std::size_t inflated = 0;
  const libdeflate_result result = libdeflate_zlib_decompress(s.inflater.get(), s.zlib.data(), s.zlib.size(),
                                                              s.filtered.data(), s.filtered.size(), &inflated);
  if (result != LIBDEFLATE_SUCCESS || inflated != s.filtered.size())
    throw damaged(fmt::format("the image data does not inflate to {}x{} pixels", width, height));
  Image8U out;
  out.width = static_cast<int>(width);
  out.height = static_cast<int>(height);
  out.channels = 1;
  out.pixels.resize(static_cast<std::size_t>(width) * height);
  std::uint8_t* dst = out.pixels.data();
  const std::uint8_t* prior = nullptr;  // the row above, unfiltered (none for the first)
  for (std::uint32_t y = 0; y < height; ++y, prior = dst, dst += width) {
    const std::uint8_t filter = s.filtered[y * stride];
    const std::uint8_t* src = s.filtered.data() + y * stride + 1;
    switch (filter) {
      case 0:
        std::memcpy(dst, src, width);
        break;
      case 1:  // sub
        dst[0] = src[0];
        for (std::uint32_t x = 1; x < width; ++x) dst[x] = static_cast<std::uint8_t>(src[x] + dst[x - 1]);
        break;
      case 2:  // up
        if (!prior) {
          std::memcpy(dst, src, width);
        } else {
          for (std::uint32_t x = 0; x < width; ++x) dst[x] = static_cast<std::uint8_t>(src[x] + prior[x]);
        }
        break;
      case 3:  // average
        for (std::uint32_t x = 0; x < width; ++x) {
          const int left = x > 0 ? dst[x - 1] : 0, up = prior ? prior[x] : 0;
          dst[x] = static_cast<std::uint8_t>(src[x] + ((left + up) >> 1));
        }
        break;
      case 4:  // paeth
        for (std::uint32_t x = 0; x < width; ++x) {
          const int left = x > 0 ? dst[x - 1] : 0, up = prior ? prior[x] : 0, corner = x > 0 && prior ? prior[x - 1] : 0;
          dst[x] = static_cast<std::uint8_t>(src[x] + paeth(left, up, corner));
        }
        break;
      default:
        throw damaged(fmt::format("unknown filter type {} on row {}", filter, y));
    }
  }
  return out;
}

}  // namespace dlvins::io
