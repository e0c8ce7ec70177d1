#include "dlvins/io/bag/decompress.h"

#include <bzlib.h>
#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <memory>

#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::io::bag {
namespace {

void grow(std::vector<std::uint8_t>& out, std::size_t used, std::size_t limit) {
  if (used < out.size()) return;
  out.resize(std::min<std::size_t>(limit + 1, std::max<std::size_t>(out.size() * 2, 64 * 1024)));
}

/// A first size for the output: the header's, unless it is far beyond what the input could hold
/// (then it grows as decompression proceeds); never less than the capacity already there.
void startOutput(std::vector<std::uint8_t>& out, std::size_t in_size, std::size_t ratio, std::size_t size) {
  const std::size_t plausible = std::min<std::size_t>(size + 1, in_size * ratio + 1024);
  out.resize(std::min<std::size_t>(size + 1, std::max(plausible, out.capacity())));
}

void lz4(std::span<const std::uint8_t> in, std::size_t size, std::vector<std::uint8_t>& out) {
  LZ4F_dctx* raw = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION)))
    throw InputError("cannot create an lz4 decompression context");
  std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> ctx(raw, &LZ4F_freeDecompressionContext);
  startOutput(out, in.size(), 4, size);
  std::size_t in_pos = 0, out_pos = 0, hint = 1;
  while (in_pos < in.size() && hint != 0) {
    grow(out, out_pos, size);
    std::size_t out_n = out.size() - out_pos, in_n = in.size() - in_pos;
    hint = LZ4F_decompress(ctx.get(), out.data() + out_pos, &out_n, in.data() + in_pos, &in_n, nullptr);
    if (LZ4F_isError(hint)) throw InputError(LZ4F_getErrorName(hint));
    in_pos += in_n;
    out_pos += out_n;
    if (out_pos > size) break;
    if (in_n == 0 && out_n == 0 && out_pos < out.size()) break;  // no progress: truncated frame
  }
  if (hint != 0) throw InputError("the frame ends early");
  if (in_pos != in.size()) throw InputError(fmt::format("{} bytes after the end of its frame", in.size() - in_pos));
  if (out_pos != size)
    throw InputError(fmt::format("{} bytes decompressed, its header says {}",
                                 out_pos > size ? "more than " + std::to_string(size) : std::to_string(out_pos), size));
  out.resize(out_pos);
}

void bz2(std::span<const std::uint8_t> in, std::size_t size, std::vector<std::uint8_t>& out) {
  bz_stream stream{};
  if (BZ2_bzDecompressInit(&stream, 0, 0) != BZ_OK) throw InputError("cannot create a bz2 decompression context");
  struct End {
    bz_stream* s;
    ~End() { BZ2_bzDecompressEnd(s); }
  } end{&stream};
  startOutput(out, in.size(), 8, size);
  stream.next_in = const_cast<char*>(reinterpret_cast<const char*>(in.data()));
  stream.avail_in = unsigned(in.size());
  std::size_t out_pos = 0;
  int rc = BZ_OK;
  while (rc == BZ_OK) {
    grow(out, out_pos, size);
    if (out_pos > size) break;
    stream.next_out = reinterpret_cast<char*>(out.data() + out_pos);
    stream.avail_out = unsigned(out.size() - out_pos);
    rc = BZ2_bzDecompress(&stream);
    out_pos = out.size() - stream.avail_out;
    if (rc == BZ_OK && stream.avail_in == 0 && stream.avail_out != 0) break;  // input ends inside the stream
  }
  if (rc != BZ_STREAM_END)
    throw InputError(rc == BZ_OK ? std::string("the stream ends early") : fmt::format("libbz2 error {}", rc));
  if (out_pos != size) throw InputError(fmt::format("{} bytes decompressed, its header says {}", out_pos, size));
  out.resize(out_pos);
}

void zstd(std::span<const std::uint8_t> in, std::size_t size, std::vector<std::uint8_t>& out) {
  // One frame of a known size: the frame header says it before anything is allocated.
  const unsigned long long content = ZSTD_getFrameContentSize(in.data(), in.size());
  if (content == ZSTD_CONTENTSIZE_ERROR) throw InputError("not a zstd frame");
  if (content != ZSTD_CONTENTSIZE_UNKNOWN && content != size)
    throw InputError(fmt::format("the zstd frame holds {} bytes, its header says {}", content, size));
  thread_local std::unique_ptr<ZSTD_DCtx, decltype(&ZSTD_freeDCtx)> ctx(ZSTD_createDCtx(), &ZSTD_freeDCtx);
  out.resize(size);
  const std::size_t n = ZSTD_decompressDCtx(ctx.get(), out.data(), out.size(), in.data(), in.size());
  if (ZSTD_isError(n)) throw InputError(ZSTD_getErrorName(n));
  if (n != size) throw InputError(fmt::format("{} bytes decompressed, its header says {}", n, size));
}

}  // namespace

void decompress(const std::string& compression, std::span<const std::uint8_t> in, std::uint64_t size,
                std::vector<std::uint8_t>& out) {
  const auto n = static_cast<std::size_t>(size);
  if (compression == "lz4") return lz4(in, n, out);
  if (compression == "bz2") return bz2(in, n, out);
  if (compression == "zstd") return zstd(in, n, out);
  throw InputError(fmt::format("unknown compression '{}'", compression));
}

}  // namespace dlvins::io::bag
