#pragma once
/// \file
/// The records of the ROS 1 bag format 2.0 (http://wiki.ros.org/Bags/Format/2.0), read with every
/// length checked against what is left of its record, chunk or file before anything is allocated.
/// A record is: uint32 header_len, header (fields of uint32 len + "name=value"), uint32 data_len,
/// data. Errors are InputError naming the file and the byte offset ("offset N") of the record.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dlvins/core/timestamp.h"

namespace dlvins::io::bag::rosbag1 {

/// Record op codes.
enum class Op : std::uint8_t {
  message_data = 0x02,
  bag_header = 0x03,
  index_data = 0x04,
  chunk = 0x05,
  chunk_info = 0x06,
  connection = 0x07,
};

/// A file read with pread at explicit offsets (no shared cursor).
class BagFile {
 public:
  explicit BagFile(const std::filesystem::path& path);
  ~BagFile();
  BagFile(const BagFile&) = delete;
  BagFile& operator=(const BagFile&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::uint64_t size() const { return size_; }
  /// Reads exactly `out.size()` bytes at `offset`; InputError "truncated" when the file ends first.
  void read(std::uint64_t offset, std::span<std::uint8_t> out, std::string_view what) const;

  /// InputError naming the file with "offset N: " before `message`.
  [[noreturn]] void fail(std::uint64_t offset, const std::string& message, const std::string& field = "") const;

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

/// A record header's fields, in stored order (values are raw bytes).
struct RecordHeader {
  std::vector<std::pair<std::string, std::string>> fields;

  const std::string* find(std::string_view name) const;
  /// The field's value; InputError (via `file.fail(offset, ...)`) when it is missing or has the
  /// wrong size.
  const std::string& string(std::string_view name, const BagFile& file, std::uint64_t offset) const;
  std::uint8_t u8(std::string_view name, const BagFile& file, std::uint64_t offset) const;
  std::uint32_t u32(std::string_view name, const BagFile& file, std::uint64_t offset) const;
  std::uint64_t u64(std::string_view name, const BagFile& file, std::uint64_t offset) const;
  /// A ROS time (uint32 sec, uint32 nsec < 1e9) as nanoseconds.
  Timestamp time(std::string_view name, const BagFile& file, std::uint64_t offset) const;
};

/// Parses header fields from `bytes`; `offset` (of the header's first byte) only names the place.
RecordHeader parseHeader(std::span<const std::uint8_t> bytes, const BagFile& file, std::uint64_t offset);

/// A record located in the file (its data not read).
struct RecordRef {
  std::uint64_t offset = 0;  ///< of its header_len field
  RecordHeader header;
  Op op{};
  std::uint64_t data_offset = 0;  ///< of its first data byte
  std::uint32_t data_len = 0;
  std::uint64_t end() const { return data_offset + data_len; }
};

/// Reads the record at `offset` of the file, which must lie wholly before `limit`.
RecordRef readRecord(const BagFile& file, std::uint64_t offset, std::uint64_t limit);

/// A record inside a decompressed chunk; offsets are relative to the chunk's data.
struct ChunkRecord {
  std::size_t offset = 0;
  RecordHeader header;
  Op op{};
  std::span<const std::uint8_t> data;
};

/// Reads the record at `pos` of `chunk` (the chunk record at `chunk_offset` names the place).
ChunkRecord readChunkRecord(std::span<const std::uint8_t> chunk, std::size_t pos, const BagFile& file,
                            std::uint64_t chunk_offset);

/// Decompresses a chunk's data ("none", "lz4" (LZ4 frames, as roslz4 writes them) or "bz2") into
/// exactly `uncompressed_size` bytes, growing the output as it is produced (a corrupt size
/// allocates nothing it does not fill) into `out`, whose capacity is reused (so that chunk after
/// chunk neither zero-fills nor page-faults fresh memory). InputError on an unknown compression,
/// corrupt data or a size other than the header's.
void decompressChunk(const std::string& compression, std::span<const std::uint8_t> data,
                     std::uint32_t uncompressed_size, const BagFile& file, std::uint64_t chunk_offset,
                     std::vector<std::uint8_t>& out);

/// An error's detail without its leading "offset N: " (when an outer error names the place).
std::string withoutOffset(const std::string& detail);

/// Little-endian loads from a byte span whose size was checked by the caller.
std::uint32_t loadU32(const std::uint8_t* p);
std::uint64_t loadU64(const std::uint8_t* p);

}  // namespace dlvins::io::bag::rosbag1
