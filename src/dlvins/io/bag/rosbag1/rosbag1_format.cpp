#include "dlvins/io/bag/rosbag1/rosbag1_format.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <memory>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/decompress.h"

namespace dlvins::io::bag::rosbag1 {

std::uint32_t loadU32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

std::uint64_t loadU64(const std::uint8_t* p) { return std::uint64_t(loadU32(p)) | std::uint64_t(loadU32(p + 4)) << 32; }

BagFile::BagFile(const std::filesystem::path& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) throw InputError(fmt::format("cannot open: {}", std::strerror(errno)), {path.string(), 0, ""});
  struct stat st {};
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    throw InputError("not a regular file", {path.string(), 0, ""});
  }
  size_ = std::uint64_t(st.st_size);
}

BagFile::~BagFile() {
  if (fd_ >= 0) ::close(fd_);
}

void BagFile::fail(std::uint64_t offset, const std::string& message, const std::string& field) const {
  throw InputError(fmt::format("offset {}: {}", offset, message), {path_.string(), 0, field});
}

void BagFile::read(std::uint64_t offset, std::span<std::uint8_t> out, std::string_view what) const {
  if (offset > size_ || out.size() > size_ - offset)
    fail(offset, fmt::format("truncated bag: {} needs {} bytes, the file has {} left", what, out.size(),
                             offset > size_ ? 0 : size_ - offset));
  std::size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::pread(fd_, out.data() + done, out.size() - done, off_t(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      fail(offset, fmt::format("cannot read {} ({} of {} bytes): {}", what, done, out.size(),
                               n < 0 ? std::strerror(errno) : "end of file"));
    done += std::size_t(n);
  }
}

const std::string* RecordHeader::find(std::string_view name) const {
  for (const auto& [key, value] : fields)
    if (key == name) return &value;
  return nullptr;
}

const std::string& RecordHeader::string(std::string_view name, const BagFile& file, std::uint64_t offset) const {
  const std::string* value = find(name);
  if (value == nullptr) file.fail(offset, fmt::format("record header has no '{}' field", name));
  return *value;
}

namespace {
const std::string& sized(const RecordHeader& header, std::string_view name, std::size_t size, const BagFile& file,
                         std::uint64_t offset) {
  const std::string& value = header.string(name, file, offset);
  if (value.size() != size)
    file.fail(offset, fmt::format("record header field '{}' has {} bytes, expected {}", name, value.size(), size));
  return value;
}
const std::uint8_t* bytes(const std::string& s) { return reinterpret_cast<const std::uint8_t*>(s.data()); }
}  // namespace

std::uint8_t RecordHeader::u8(std::string_view name, const BagFile& file, std::uint64_t offset) const {
  return std::uint8_t(sized(*this, name, 1, file, offset)[0]);
}

std::uint32_t RecordHeader::u32(std::string_view name, const BagFile& file, std::uint64_t offset) const {
  return loadU32(bytes(sized(*this, name, 4, file, offset)));
}

std::uint64_t RecordHeader::u64(std::string_view name, const BagFile& file, std::uint64_t offset) const {
  return loadU64(bytes(sized(*this, name, 8, file, offset)));
}

Timestamp RecordHeader::time(std::string_view name, const BagFile& file, std::uint64_t offset) const {
  const std::uint8_t* p = bytes(sized(*this, name, 8, file, offset));
  const std::uint32_t sec = loadU32(p), nsec = loadU32(p + 4);
  if (nsec >= 1000000000u) file.fail(offset, fmt::format("time field '{}' has nsec {} (>= 1e9)", name, nsec));
  return Timestamp(sec) * 1000000000 + Timestamp(nsec);
}

RecordHeader parseHeader(std::span<const std::uint8_t> data, const BagFile& file, std::uint64_t offset) {
  RecordHeader header;
  std::size_t pos = 0;
  while (pos < data.size()) {
    if (data.size() - pos < 4) file.fail(offset + pos, "record header ends inside a field length");
    const std::uint32_t len = loadU32(data.data() + pos);
    pos += 4;
    if (len > data.size() - pos)
      file.fail(offset + pos - 4,
                fmt::format("record header field of {} bytes, only {} left in the header", len, data.size() - pos));
    const auto* begin = reinterpret_cast<const char*>(data.data() + pos);
    const std::string_view field(begin, len);
    const std::size_t eq = field.find('=');
    if (eq == std::string_view::npos) file.fail(offset + pos - 4, "record header field without '='");
    header.fields.emplace_back(std::string(field.substr(0, eq)), std::string(field.substr(eq + 1)));
    pos += len;
  }
  return header;
}

namespace {
Op opOf(const RecordHeader& header, const BagFile& file, std::uint64_t offset) {
  const std::uint8_t op = header.u8("op", file, offset);
  if (op < 0x02 || op > 0x07) file.fail(offset, fmt::format("unknown record op 0x{:02x}", op));
  return Op(op);
}
}  // namespace

std::string withoutOffset(const std::string& detail) {
  if (!detail.starts_with("offset ")) return detail;
  const std::size_t colon = detail.find(": ");
  return colon == std::string::npos ? detail : detail.substr(colon + 2);
}

RecordRef readRecord(const BagFile& file, std::uint64_t offset, std::uint64_t limit) {
  // Running past the end of the file (not only of a section) is what a truncated bag looks like.
  const char* truncated = limit >= file.size() ? " of the file (truncated bag?)" : "";
  limit = std::min(limit, file.size());
  RecordRef record;
  record.offset = offset;
  std::uint8_t len_bytes[4];
  if (offset > limit || limit - offset < 8) file.fail(offset, "truncated bag: a record needs at least 8 bytes here");
  file.read(offset, len_bytes, "record header length");
  const std::uint32_t header_len = loadU32(len_bytes);
  if (header_len > limit - offset - 8)
    file.fail(offset, fmt::format("record header length {} exceeds the {} bytes left{}", header_len, limit - offset - 8,
                                  truncated));
  std::vector<std::uint8_t> header_bytes(header_len);
  file.read(offset + 4, header_bytes, "record header");
  record.header = parseHeader(header_bytes, file, offset + 4);
  record.op = opOf(record.header, file, offset);
  file.read(offset + 4 + header_len, len_bytes, "record data length");
  record.data_len = loadU32(len_bytes);
  record.data_offset = offset + 8 + header_len;
  if (record.data_len > limit - record.data_offset)
    file.fail(offset, fmt::format("record data length {} exceeds the {} bytes left{}", record.data_len,
                                  limit - record.data_offset, truncated));
  return record;
}

ChunkRecord readChunkRecord(std::span<const std::uint8_t> chunk, std::size_t pos, const BagFile& file,
                            std::uint64_t chunk_offset) {
  const auto where = [&](std::size_t p) { return fmt::format("chunk at offset {}, its byte {}", chunk_offset, p); };
  if (chunk.size() - pos < 8) file.fail(chunk_offset, where(pos) + ": a record needs at least 8 bytes");
  const std::uint32_t header_len = loadU32(chunk.data() + pos);
  if (header_len > chunk.size() - pos - 8)
    file.fail(chunk_offset, where(pos) + fmt::format(": record header length {} exceeds the {} bytes left in the chunk",
                                                     header_len, chunk.size() - pos - 8));
  ChunkRecord record;
  record.offset = pos;
  try {
    record.header = parseHeader(chunk.subspan(pos + 4, header_len), file, chunk_offset);
    record.op = opOf(record.header, file, chunk_offset);
  } catch (const InputError& e) {
    file.fail(chunk_offset, where(pos) + ": " + withoutOffset(e.detail()));
  }
  const std::size_t data_at = pos + 8 + header_len;
  const std::uint32_t data_len = loadU32(chunk.data() + pos + 4 + header_len);
  if (data_len > chunk.size() - data_at)
    file.fail(chunk_offset, where(pos) + fmt::format(": record data length {} exceeds the {} bytes left in the chunk",
                                                     data_len, chunk.size() - data_at));
  record.data = chunk.subspan(data_at, data_len);
  return record;
}

void decompressChunk(const std::string& compression, std::span<const std::uint8_t> data,
                     std::uint32_t uncompressed_size, const BagFile& file, std::uint64_t chunk_offset,
                     std::vector<std::uint8_t>& out) {
  if (compression == "none") {
    if (data.size() != uncompressed_size)
      file.fail(chunk_offset,
                fmt::format("uncompressed chunk of {} bytes, its header says {}", data.size(), uncompressed_size),
                "size");
    out.assign(data.begin(), data.end());
    return;
  }
  if (compression != "lz4" && compression != "bz2")
    file.fail(chunk_offset, fmt::format("unknown chunk compression '{}' (none, lz4, bz2)", compression), "compression");
  try {
    decompress(compression, data, uncompressed_size, out);
  } catch (const InputError& e) {
    file.fail(chunk_offset, fmt::format("corrupt {} chunk: {}", compression, e.detail()), "compression");
  }
}

}  // namespace dlvins::io::bag::rosbag1
