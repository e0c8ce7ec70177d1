// Our MCAP writer, laid out as the mcap library lays out rosbag2's files: magic, Header (profile
// "ros2"), chunks (Schema and Channel records inside the chunk that first needs them), each
// followed by its Message Index records, Data End; then the summary: Schemas, Channels, Statistics,
// Chunk Indexes, one Summary Offset per group, Footer (with the summary's CRC), magic.
#include <lz4frame.h>
#include <zstd.h>

#include <cstdio>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/rosbag2/mcap_format.h"
#include "dlvins/io/bag/rosbag2/storage.h"

namespace dlvins::io::bag::rosbag2 {
namespace fs = std::filesystem;
using namespace mcap;

namespace {

struct TopicRecord {
  std::string name, type, definition;
  bool emitted = false;  ///< its Schema and Channel are in the file already
};

class McapWriter final : public StorageFileWriter {
 public:
  McapWriter(const fs::path& path, std::string compression, std::size_t chunk_bytes)
      : name_(path.string()), compression_(std::move(compression)), chunk_bytes_(std::max<std::size_t>(chunk_bytes, 1)) {
    if (compression_ == "none") compression_.clear();
    if (!compression_.empty() && compression_ != "lz4" && compression_ != "zstd")
      throw InputError(fmt::format("unknown MCAP compression '{}' (none, lz4, zstd)", compression_),
                       {name_, 0, "compression"});
    file_ = std::fopen(name_.c_str(), "wb");
    if (!file_) throw InputError("cannot create the MCAP file", {name_, 0, ""});
    Out o;
    o.raw(kMagic);
    const auto at = o.begin(kHeader);
    o.str("ros2");
    o.str("dlvins");
    o.end(at);
    put(o.b, true);
  }
  ~McapWriter() override {
    if (file_) std::fclose(file_);
  }

  void addTopic(std::size_t id, const std::string& name, const std::string& type, const std::string& definition) override {
    if (id != topics_.size()) throw std::logic_error("McapWriter: topic ids must be dense");
    if (id >= 65535) throw InputError("an MCAP file holds at most 65535 channels", {name_, 0, "topic"});
    topics_.push_back({name, type, definition});
  }

  void write(std::size_t topic, Timestamp time_ns, const std::vector<std::uint8_t>& data) override {
    TopicRecord& t = topics_.at(topic);
    const auto id = static_cast<std::uint16_t>(topic + 1);
    if (!t.emitted) {
      t.emitted = true;
      schemaRecord(chunk_, id, t);
      channelRecord(chunk_, id, t);
    }
    const auto ts = static_cast<std::uint64_t>(time_ns);
    index_[id].push_back({ts, chunk_.b.size()});
    const auto at = chunk_.begin(kMessage);
    chunk_.u16(id);
    chunk_.u32(static_cast<std::uint32_t>(sequence_[id]++));
    chunk_.u64(ts);
    chunk_.u64(ts);
    chunk_.raw(data);
    chunk_.end(at);
    chunk_start_ = std::min(chunk_start_, ts);
    chunk_end_ = std::max(chunk_end_, ts);
    ++counts_[id];
    ++message_count_;
    start_ = std::min(start_, ts);
    end_ = std::max(end_, ts);
    if (chunk_.b.size() >= chunk_bytes_) flushChunk();
  }

  void close(const std::string&) override {
    if (!file_) return;
    flushChunk();
    for (std::size_t i = 0; i < topics_.size(); ++i) {  // topics without messages are in the file too
      if (topics_[i].emitted) continue;
      Out o;
      schemaRecord(o, static_cast<std::uint16_t>(i + 1), topics_[i]);
      channelRecord(o, static_cast<std::uint16_t>(i + 1), topics_[i]);
      put(o.b, true);
    }
    Out end;
    const auto at = end.begin(kDataEnd);
    end.u32(data_crc_);
    end.end(at);
    put(end.b, false);

    // Summary.
    const std::uint64_t summary_start = offset_;
    Out s;
    std::vector<std::tuple<Op, std::uint64_t, std::uint64_t>> groups;
    auto group = [&](Op op, auto&& body) {
      const std::uint64_t from = s.b.size();
      body();
      if (s.b.size() > from) groups.emplace_back(op, summary_start + from, s.b.size() - from);
    };
    group(kSchema, [&] {
      for (std::size_t i = 0; i < topics_.size(); ++i) schemaRecord(s, static_cast<std::uint16_t>(i + 1), topics_[i]);
    });
    group(kChannel, [&] {
      for (std::size_t i = 0; i < topics_.size(); ++i) channelRecord(s, static_cast<std::uint16_t>(i + 1), topics_[i]);
    });
    group(kStatistics, [&] {
      const auto a = s.begin(kStatistics);
      s.u64(message_count_);
      s.u16(static_cast<std::uint16_t>(topics_.size()));
      s.u32(static_cast<std::uint32_t>(topics_.size()));
      s.u32(0);
      s.u32(0);
      s.u32(static_cast<std::uint32_t>(chunk_indexes_.size()));
      s.u64(message_count_ ? start_ : 0);
      s.u64(message_count_ ? end_ : 0);
      s.u32(static_cast<std::uint32_t>(counts_.size() * 10));
      for (const auto& [id, n] : counts_) {
        s.u16(id);
        s.u64(n);
      }
      s.end(a);
    });
    group(kChunkIndex, [&] {
      for (const auto& c : chunk_indexes_) s.raw(c);
    });
    const std::uint64_t offsets_start = summary_start + s.b.size();
    for (const auto& [op, from, len] : groups) {
      const auto a = s.begin(kSummaryOffset);
      s.u8(op);
      s.u64(from);
      s.u64(len);
      s.end(a);
    }
    s.u8(kFooter);  // its length is in the CRC, so written as is
    s.u64(20);
    s.u64(summary_start);
    s.u64(offsets_start);
    s.u32(crc32(s.b));
    s.raw(kMagic);
    put(s.b, false);
    const bool ok = std::fflush(file_) == 0;
    std::fclose(file_);
    file_ = nullptr;
    if (!ok) throw InputError("cannot write the MCAP file (disk full?)", {name_, 0, ""});
  }

 private:
  static void schemaRecord(Out& o, std::uint16_t id, const TopicRecord& t) {
    const auto a = o.begin(kSchema);
    o.u16(id);
    o.str(t.type);
    o.str("ros2msg");
    o.str(t.definition);
    o.end(a);
  }
  static void channelRecord(Out& o, std::uint16_t id, const TopicRecord& t) {
    const auto a = o.begin(kChannel);
    o.u16(id);
    o.u16(id);
    o.str(t.name);
    o.str("cdr");
    Out meta;
    meta.str("offered_qos_profiles");
    meta.str("");
    o.u32(static_cast<std::uint32_t>(meta.b.size()));
    o.raw(meta.b);
    o.end(a);
  }

  void put(std::span<const std::uint8_t> bytes, bool data_section) {
    if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size())
      throw InputError("cannot write the MCAP file (disk full?)", {name_, 0, ""});
    if (data_section) data_crc_ = crc32(bytes, data_crc_);
    offset_ += bytes.size();
  }

  void flushChunk() {
    if (chunk_.b.empty()) return;
    const std::uint64_t chunk_offset = offset_;
    const std::uint32_t crc = crc32(chunk_.b);
    std::span<const std::uint8_t> payload = chunk_.b;
    if (compression_ == "zstd") {
      packed_.resize(ZSTD_compressBound(chunk_.b.size()));
      const std::size_t n = ZSTD_compress(packed_.data(), packed_.size(), chunk_.b.data(), chunk_.b.size(), 1);
      if (ZSTD_isError(n)) throw InputError(fmt::format("zstd: {}", ZSTD_getErrorName(n)), {name_, 0, ""});
      payload = std::span<const std::uint8_t>(packed_.data(), n);
    } else if (compression_ == "lz4") {
      LZ4F_preferences_t prefs{};
      packed_.resize(LZ4F_compressFrameBound(chunk_.b.size(), &prefs));
      const std::size_t n = LZ4F_compressFrame(packed_.data(), packed_.size(), chunk_.b.data(), chunk_.b.size(), &prefs);
      if (LZ4F_isError(n)) throw InputError(fmt::format("lz4: {}", LZ4F_getErrorName(n)), {name_, 0, ""});
      payload = std::span<const std::uint8_t>(packed_.data(), n);
    }
    Out head;
    const auto a = head.begin(kChunk);
    head.u64(chunk_start_);
    head.u64(chunk_end_);
    head.u64(chunk_.b.size());
    head.u32(crc);
    head.str(compression_);
    head.u64(payload.size());
    const std::uint64_t record_len = head.b.size() - 9 + payload.size();
    std::memcpy(head.b.data() + a, &record_len, 8);
    put(head.b, true);
    put(payload, true);
    const std::uint64_t chunk_length = offset_ - chunk_offset;

    Out idx;
    std::map<std::uint16_t, std::uint64_t> offsets;
    for (const auto& [id, entries] : index_) {
      offsets[id] = offset_ + idx.b.size();
      const auto m = idx.begin(kMessageIndex);
      idx.u16(id);
      idx.u32(static_cast<std::uint32_t>(entries.size() * 16));
      for (const auto& [t, pos] : entries) {
        idx.u64(t);
        idx.u64(pos);
      }
      idx.end(m);
    }
    const std::uint64_t index_length = idx.b.size();
    put(idx.b, true);

    Out ci;
    const auto c = ci.begin(kChunkIndex);
    ci.u64(chunk_start_);
    ci.u64(chunk_end_);
    ci.u64(chunk_offset);
    ci.u64(chunk_length);
    ci.u32(static_cast<std::uint32_t>(offsets.size() * 10));
    for (const auto& [id, off] : offsets) {
      ci.u16(id);
      ci.u64(off);
    }
    ci.u64(index_length);
    ci.str(compression_);
    ci.u64(payload.size());
    ci.u64(chunk_.b.size());
    ci.end(c);
    chunk_indexes_.push_back(std::move(ci.b));

    chunk_.b.clear();
    index_.clear();
    chunk_start_ = std::numeric_limits<std::uint64_t>::max();
    chunk_end_ = 0;
  }

  std::string name_, compression_;
  std::size_t chunk_bytes_;
  std::FILE* file_ = nullptr;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  std::vector<TopicRecord> topics_;
  Out chunk_;
  std::vector<std::uint8_t> packed_;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> index_;
  std::map<std::uint16_t, std::uint64_t> sequence_, counts_;
  std::uint64_t chunk_start_ = std::numeric_limits<std::uint64_t>::max(), chunk_end_ = 0;
  std::uint64_t start_ = std::numeric_limits<std::uint64_t>::max(), end_ = 0, message_count_ = 0;
  std::vector<std::vector<std::uint8_t>> chunk_indexes_;
};

}  // namespace

std::unique_ptr<StorageFileWriter> createMcapFile(const fs::path& path, const std::string& compression,
                                                  std::size_t chunk_bytes) {
  return std::make_unique<McapWriter>(path, compression, chunk_bytes);
}

}  // namespace dlvins::io::bag::rosbag2
