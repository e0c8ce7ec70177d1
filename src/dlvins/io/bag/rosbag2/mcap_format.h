#pragma once
/// \file
/// MCAP's binary layout (https://mcap.dev/spec): little-endian records `opcode u8, length u64,
/// body`, strings and byte arrays with u32 lengths, maps with a u32 byte length. Bounds-checked
/// reading (every length is checked against what is left before anything is allocated) and
/// appending. Internal to io/bag/rosbag2/.

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <zlib.h>

namespace dlvins::io::bag::rosbag2::mcap {

inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

enum Op : std::uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
  kMessageIndex = 0x07, kChunkIndex = 0x08, kAttachment = 0x09, kAttachmentIndex = 0x0A, kStatistics = 0x0B,
  kMetadata = 0x0C, kMetadataIndex = 0x0D, kSummaryOffset = 0x0E, kDataEnd = 0x0F,
};

inline std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0) {
  // zlib's crc32 takes uInt lengths: feed it in pieces.
  std::size_t done = 0;
  while (done < bytes.size()) {
    const std::size_t n = std::min<std::size_t>(bytes.size() - done, 1u << 30);
    crc = static_cast<std::uint32_t>(::crc32(crc, bytes.data() + done, static_cast<uInt>(n)));
    done += n;
  }
  return crc;
}

/// Thrown by Cursor on an overrun; the caller turns it into an InputError with file and offset.
struct Overrun {
  std::size_t at;  ///< offset within the cursor's bytes
  std::string what;
};

class Cursor {
 public:
  Cursor(std::span<const std::uint8_t> bytes) : b_(bytes) {}
  std::size_t pos() const { return p_; }
  std::size_t left() const { return b_.size() - p_; }
  bool done() const { return p_ >= b_.size(); }
  void need(std::size_t n, const char* what) const {
    if (n > left()) throw Overrun{p_, std::string(what) + " runs past the end of its record"};
  }
  template <class T>
  T num(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, b_.data() + p_, sizeof(T));
    p_ += sizeof(T);
    return v;
  }
  std::uint8_t u8(const char* w) { return num<std::uint8_t>(w); }
  std::uint16_t u16(const char* w) { return num<std::uint16_t>(w); }
  std::uint32_t u32(const char* w) { return num<std::uint32_t>(w); }
  std::uint64_t u64(const char* w) { return num<std::uint64_t>(w); }
  std::span<const std::uint8_t> take(std::uint64_t n, const char* what) {
    if (n > left()) throw Overrun{p_, std::string(what) + " runs past the end of its record"};
    auto s = b_.subspan(p_, static_cast<std::size_t>(n));
    p_ += static_cast<std::size_t>(n);
    return s;
  }
  std::string str(const char* what) {
    auto s = take(u32(what), what);
    return std::string(reinterpret_cast<const char*>(s.data()), s.size());
  }
  std::span<const std::uint8_t> bytes32(const char* what) { return take(u32(what), what); }
  std::span<const std::uint8_t> rest() { return take(left(), "rest"); }

 private:
  std::span<const std::uint8_t> b_;
  std::size_t p_ = 0;
};

class Out {
 public:
  std::vector<std::uint8_t> b;
  template <class T>
  void num(T v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    b.insert(b.end(), p, p + sizeof(T));
  }
  void u8(std::uint8_t v) { b.push_back(v); }
  void u16(std::uint16_t v) { num(v); }
  void u32(std::uint32_t v) { num(v); }
  void u64(std::uint64_t v) { num(v); }
  void raw(std::span<const std::uint8_t> s) { b.insert(b.end(), s.begin(), s.end()); }
  void str(std::string_view s) {
    u32(static_cast<std::uint32_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
  }
  /// Starts a record; finish it with end(at).
  std::size_t begin(Op op) {
    u8(op);
    const std::size_t at = b.size();
    u64(0);
    return at;
  }
  void end(std::size_t at) {
    const std::uint64_t n = b.size() - at - 8;
    std::memcpy(b.data() + at, &n, 8);
  }
  void patch32(std::size_t at, std::uint32_t v) { std::memcpy(b.data() + at, &v, 4); }
};

}  // namespace dlvins::io::bag::rosbag2::mcap
