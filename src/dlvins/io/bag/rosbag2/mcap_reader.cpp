// Our reader of MCAP files as rosbag2 writes them (profile "ros2", cdr messages, ros2msg schemas):
// the summary's chunk indexes and the message indexes after each chunk give every chunk's time span
// and per-channel counts without decompressing; chunks are then decompressed one at a time, those
// that overlap in time merged message by message. Files without a summary (or without chunk
// indexes) are scanned once, linearly, at open.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/decompress.h"
#include "dlvins/io/bag/rosbag2/mcap_format.h"
#include "dlvins/io/bag/rosbag2/storage.h"

namespace dlvins::io::bag::rosbag2 {
namespace fs = std::filesystem;
using namespace mcap;

namespace {

/// No chunk of a camera bag comes near this; a larger claim is a corrupt length.
constexpr std::uint64_t kMaxChunkBytes = 1ull << 30;

class RandomFile {
 public:
  explicit RandomFile(const fs::path& path) : name_(path.string()) {
    fd_ = ::open(name_.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw InputError("cannot open the MCAP file", {name_, 0, ""});
    const off_t end = ::lseek(fd_, 0, SEEK_END);
    size_ = end < 0 ? 0 : static_cast<std::uint64_t>(end);
  }
  ~RandomFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  RandomFile(const RandomFile&) = delete;
  RandomFile& operator=(const RandomFile&) = delete;
  std::uint64_t size() const { return size_; }
  const std::string& name() const { return name_; }

  void read(std::uint64_t offset, std::uint64_t n, std::uint8_t* dst, const std::string& what) const {
    if (offset > size_ || n > size_ - offset)
      throw InputError(fmt::format("truncated MCAP file: {} at offset {} needs {} bytes, the file ends at {}", what,
                                   offset, n, size_),
                       {name_, 0, ""});
    std::uint64_t done = 0;
    while (done < n) {
      const ssize_t r = ::pread(fd_, dst + done, static_cast<std::size_t>(n - done), static_cast<off_t>(offset + done));
      if (r <= 0) throw InputError(fmt::format("read error at offset {} ({})", offset + done, what), {name_, 0, ""});
      done += static_cast<std::uint64_t>(r);
    }
  }
  std::vector<std::uint8_t> bytes(std::uint64_t offset, std::uint64_t n, const std::string& what) const {
    std::vector<std::uint8_t> out;
    readInto(offset, n, out, what);
    return out;
  }
  void readInto(std::uint64_t offset, std::uint64_t n, std::vector<std::uint8_t>& out, const std::string& what) const {
    if (offset > size_ || n > size_ - offset)
      throw InputError(fmt::format("truncated MCAP file: {} at offset {} needs {} bytes, the file ends at {}", what,
                                   offset, n, size_),
                       {name_, 0, ""});
    out.resize(static_cast<std::size_t>(n));
    read(offset, n, out.data(), what);
  }

 private:
  std::string name_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

struct Schema {
  std::string name, encoding, data;
};
struct Channel {
  std::uint16_t schema = 0;
  std::string topic, encoding;
};
struct ChannelStat {
  std::uint16_t channel = 0;
  std::uint64_t count = 0;
  Timestamp min = std::numeric_limits<Timestamp>::max(), max = std::numeric_limits<Timestamp>::min();
  void add(Timestamp t, std::uint64_t n = 1) {
    count += n;
    min = std::min(min, t);
    max = std::max(max, t);
  }
};
/// A chunk, or (raw) a run of messages written outside chunks.
struct ChunkEntry {
  Timestamp start = 0, end = 0;
  std::uint64_t offset = 0, length = 0;  ///< the Chunk record from its opcode (raw: the run of records)
  std::uint64_t index_offset = 0, index_length = 0;
  bool raw = false;
  std::vector<ChannelStat> stats;
  ChannelStat& stat(std::uint16_t channel) {
    for (auto& s : stats)
      if (s.channel == channel) return s;
    stats.push_back({channel});
    return stats.back();
  }
};
struct MsgRef {
  Timestamp time;
  std::uint32_t pos, len;  ///< data within the chunk's records
  std::uint16_t channel;
};
struct Loaded {
  std::vector<std::uint8_t> records;
  std::vector<MsgRef> msgs;
  std::size_t i = 0;
  std::uint64_t order = 0;  ///< file offset of the chunk (ties across chunks in stored order)
};

class McapReader final : public StorageFileReader {
 public:
  explicit McapReader(const fs::path& path) : path_(path), file_(path) {
    const std::uint64_t size = file_.size();
    std::uint8_t head[8];
    if (size < 8) throw InputError(fmt::format("not an MCAP file ({} bytes)", size), {file_.name(), 0, ""});
    file_.read(0, 8, head, "magic");
    if (std::memcmp(head, kMagic, 8) != 0)
      throw InputError("not an MCAP file: no MCAP magic at offset 0", {file_.name(), 0, ""});
    constexpr std::uint64_t kFooterRecord = 1 + 8 + 20;
    std::uint8_t tail[kFooterRecord + 8];
    if (size < 8 + kFooterRecord + 8)
      throw InputError(fmt::format("truncated MCAP file: {} bytes, no room for a footer", size), {file_.name(), 0, ""});
    file_.read(size - sizeof tail, sizeof tail, tail, "footer");
    if (std::memcmp(tail + kFooterRecord, kMagic, 8) != 0 || tail[0] != kFooter)
      throw InputError(fmt::format("truncated or incomplete MCAP file: no footer and closing magic at its end (offset "
                                   "{}); it was not closed by its writer",
                                   size - sizeof tail),
                       {file_.name(), 0, ""});
    Cursor footer(std::span<const std::uint8_t>(tail + 9, 20));
    const std::uint64_t footer_at = size - sizeof tail;
    const std::uint64_t summary_start = footer.u64("footer");
    footer.u64("footer");
    const std::uint32_t summary_crc = footer.u32("footer");
    bool have_stats = false;
    std::uint64_t stats_messages = 0;
    if (summary_start != 0) {
      if (summary_start < 8 || summary_start > footer_at)
        throw InputError(fmt::format("corrupt MCAP footer: summary start {} outside the file", summary_start),
                         {file_.name(), 0, ""});
      auto summary = file_.bytes(summary_start, footer_at + 1 + 8 + 16 - summary_start, "summary section");
      if (summary_crc != 0 && crc32(summary) != summary_crc)
        throw InputError(fmt::format("corrupt MCAP summary section at offset {}: CRC mismatch", summary_start),
                         {file_.name(), 0, ""});
      forRecords(std::span<const std::uint8_t>(summary).first(static_cast<std::size_t>(footer_at - summary_start)),
                 summary_start, "summary", [&](std::uint8_t op, Cursor& c, std::uint64_t at) {
                   if (op == kSchema) readSchema(c);
                   else if (op == kChannel) readChannel(c);
                   else if (op == kChunkIndex) readChunkIndex(c, at);
                   else if (op == kStatistics) {
                     have_stats = true;
                     stats_messages = c.u64("statistics");
                   }
                 });
    }
    if (chunks_.empty() && (!have_stats || stats_messages > 0)) {
      linearScan();
    } else {
      std::uint64_t indexed = 0;
      for (auto& chunk : chunks_) {
        indexChunk(chunk);
        for (const auto& st : chunk.stats) indexed += st.count;
      }
      // Messages outside chunks (or chunks the summary does not list): the summary does not cover
      // the file, so read the file itself.
      if (have_stats && indexed != stats_messages) linearScan();
    }
    std::sort(chunks_.begin(), chunks_.end(), [](const ChunkEntry& a, const ChunkEntry& b) { return a.offset < b.offset; });
    channel_topic_.assign(65536, -1);
    for (const auto& [id, ch] : channels_) {
      FileTopic t;
      t.name = ch.topic;
      t.serialization = ch.encoding;
      if (auto it = schemas_.find(ch.schema); it != schemas_.end()) {
        t.type = it->second.name;
        t.definition = it->second.data;
      }
      channel_topic_[id] = static_cast<int>(topics_.size());
      topics_.push_back(std::move(t));
    }
    for (const auto& chunk : chunks_)
      for (const auto& s : chunk.stats) {
        FileTopic& t = topics_.at(topicOfChannel(s.channel, chunk.offset));
        t.first_ns = t.count == 0 ? s.min : std::min(t.first_ns, s.min);
        t.last_ns = t.count == 0 ? s.max : std::max(t.last_ns, s.max);
        t.count += s.count;
      }
    select(std::vector<bool>(topics_.size(), true), 0, 0);
  }

  const fs::path& path() const override { return path_; }
  const std::vector<FileTopic>& topics() const override { return topics_; }

  std::vector<std::uint64_t> countBefore(Timestamp t_ns) override {
    std::vector<std::uint64_t> out(topics_.size(), 0);
    for (auto& chunk : chunks_) {
      bool partial = false;
      for (const auto& s : chunk.stats) {
        if (s.max < t_ns) out[topicOfChannel(s.channel, chunk.offset)] += s.count;
        else if (s.min < t_ns) partial = true;
      }
      if (!partial) continue;
      // The chunk straddles t: count its messages one by one (its message index, or its records).
      std::vector<ChannelStat> before;
      if (chunk.index_length != 0) {
        readMessageIndex(chunk, [&](std::uint16_t ch, Timestamp t) {
          if (t < t_ns) statOf(before, ch).add(t);
        });
      } else {
        Loaded l;
        loadChunk(chunk, l, [&](std::uint16_t) { return true; });
        for (const auto& m : l.msgs)
          if (m.time < t_ns) statOf(before, m.channel).add(m.time);
      }
      for (const auto& s : chunk.stats)
        if (s.max >= t_ns && s.min < t_ns)
          for (const auto& b : before)
            if (b.channel == s.channel) out[topicOfChannel(s.channel, chunk.offset)] += b.count;
    }
    return out;
  }

  void select(const std::vector<bool>& wanted, Timestamp begin_ns, Timestamp end_ns) override {
    wanted_channel_.assign(65536, false);
    for (const auto& [id, ch] : channels_) wanted_channel_[id] = wanted.at(static_cast<std::size_t>(channel_topic_[id]));
    begin_ = begin_ns;
    end_ = end_ns;
    candidates_.clear();
    active_.clear();
    next_candidate_ = 0;
    for (std::size_t i = 0; i < chunks_.size(); ++i) {
      Timestamp key = std::numeric_limits<Timestamp>::max();
      for (const auto& s : chunks_[i].stats)
        if (wanted_channel_[s.channel] && s.max >= begin_ns && (end_ns == 0 || s.min < end_ns))
          key = std::min(key, std::max(s.min, begin_ns));
      if (key != std::numeric_limits<Timestamp>::max()) candidates_.push_back({key, i});
    }
    std::stable_sort(candidates_.begin(), candidates_.end(),
                     [](const Candidate& a, const Candidate& b) { return a.key < b.key; });
  }

  void release() override {
    active_.clear();
    spare_.clear();
  }

  std::optional<FileMessage> next() override {
    for (;;) {
      Loaded* best = nullptr;
      std::size_t best_i = 0;
      for (std::size_t i = 0; i < active_.size(); ++i) {
        Loaded* l = active_[i].get();
        if (!best || l->msgs[l->i].time < best->msgs[best->i].time ||
            (l->msgs[l->i].time == best->msgs[best->i].time && l->order < best->order)) {
          best = l;
          best_i = i;
        }
      }
      // A chunk that may hold a message before the earliest loaded one is loaded first.
      if (next_candidate_ < candidates_.size() &&
          (!best || candidates_[next_candidate_].key <= best->msgs[best->i].time)) {
        auto l = std::make_unique<Loaded>();
        if (!spare_.empty()) {
          l->records = std::move(spare_.back());
          spare_.pop_back();
        }
        ChunkEntry& chunk = chunks_[candidates_[next_candidate_++].chunk];
        loadChunk(chunk, *l, [&](std::uint16_t ch) { return wanted_channel_[ch]; });
        std::erase_if(l->msgs, [&](const MsgRef& m) { return m.time < begin_ || (end_ != 0 && m.time >= end_); });
        if (!l->msgs.empty()) active_.push_back(std::move(l));
        else spare_.push_back(std::move(l->records));
        continue;
      }
      if (!best) return std::nullopt;
      const MsgRef& m = best->msgs[best->i++];
      FileMessage out;
      out.topic = static_cast<std::size_t>(channel_topic_[m.channel]);
      out.time_ns = m.time;
      out.data.assign(best->records.data() + m.pos, best->records.data() + m.pos + m.len);
      if (best->i == best->msgs.size()) {
        if (spare_.size() < 2) spare_.push_back(std::move(best->records));
        active_.erase(active_.begin() + static_cast<std::ptrdiff_t>(best_i));
      }
      return out;
    }
  }

 private:
  struct Candidate {
    Timestamp key;
    std::size_t chunk;
  };

  static ChannelStat& statOf(std::vector<ChannelStat>& v, std::uint16_t ch) {
    for (auto& s : v)
      if (s.channel == ch) return s;
    v.push_back({ch});
    return v.back();
  }

  std::size_t topicOfChannel(std::uint16_t channel, std::uint64_t at) const {
    const int t = channel_topic_.empty() ? -1 : channel_topic_[channel];
    if (t < 0)
      throw InputError(fmt::format("corrupt MCAP file: a message at offset {} names channel {}, which no Channel record "
                                   "declares",
                                   at, channel),
                       {file_.name(), 0, ""});
    return static_cast<std::size_t>(t);
  }

  /// Calls f(opcode, body cursor, record offset in the file) for each record of `bytes`.
  template <class F>
  void forRecords(std::span<const std::uint8_t> bytes, std::uint64_t base, const char* where, F&& f) const {
    std::size_t p = 0;
    while (p < bytes.size()) {
      if (bytes.size() - p < 9)
        throw InputError(fmt::format("corrupt MCAP {}: a record header at offset {} is cut off", where, base + p),
                         {file_.name(), 0, ""});
      const std::uint8_t op = bytes[p];
      std::uint64_t len;
      std::memcpy(&len, bytes.data() + p + 1, 8);
      if (len > bytes.size() - p - 9)
        throw InputError(fmt::format("corrupt MCAP {}: the record (opcode 0x{:02x}) at offset {} says {} bytes, only {} "
                                     "are left",
                                     where, op, base + p, len, bytes.size() - p - 9),
                         {file_.name(), 0, ""});
      Cursor c(bytes.subspan(p + 9, static_cast<std::size_t>(len)));
      try {
        f(op, c, base + p);
      } catch (const Overrun& o) {
        throw InputError(fmt::format("corrupt MCAP {}: record (opcode 0x{:02x}) at offset {}: {}", where, op, base + p,
                                     o.what),
                         {file_.name(), 0, ""});
      }
      p += 9 + static_cast<std::size_t>(len);
    }
  }

  void readSchema(Cursor& c) {
    const std::uint16_t id = c.u16("schema id");
    Schema s;
    s.name = c.str("schema name");
    s.encoding = c.str("schema encoding");
    auto data = c.bytes32("schema data");
    s.data.assign(reinterpret_cast<const char*>(data.data()), data.size());
    schemas_[id] = std::move(s);
  }
  void readChannel(Cursor& c) {
    const std::uint16_t id = c.u16("channel id");
    Channel ch;
    ch.schema = c.u16("channel schema id");
    ch.topic = c.str("channel topic");
    ch.encoding = c.str("channel message encoding");
    channels_[id] = std::move(ch);
  }
  void readChunkIndex(Cursor& c, std::uint64_t at) {
    ChunkEntry e;
    e.start = static_cast<Timestamp>(c.u64("chunk index"));
    e.end = static_cast<Timestamp>(c.u64("chunk index"));
    e.offset = c.u64("chunk index");
    e.length = c.u64("chunk index");
    auto map = c.bytes32("chunk index message index offsets");
    std::uint64_t first_index = std::numeric_limits<std::uint64_t>::max();
    Cursor m(map);
    while (!m.done()) {
      m.u16("message index offsets");
      first_index = std::min(first_index, m.u64("message index offsets"));
    }
    e.index_length = c.u64("chunk index");
    e.index_offset = first_index == std::numeric_limits<std::uint64_t>::max() ? e.offset + e.length : first_index;
    if (e.offset < 8 || e.offset > file_.size() || e.length > file_.size() - e.offset || e.length < 9 + 28 + 4 + 8 ||
        e.index_offset > file_.size() || e.index_length > file_.size() - e.index_offset)
      throw InputError(fmt::format("corrupt MCAP chunk index at offset {}: chunk at {} (+{}) or its message index at {} "
                                   "(+{}) lies outside the file ({} bytes)",
                                   at, e.offset, e.length, e.index_offset, e.index_length, file_.size()),
                       {file_.name(), 0, ""});
    chunks_.push_back(std::move(e));
  }

  template <class F>
  void readMessageIndex(const ChunkEntry& chunk, F&& f) const {
    auto bytes = file_.bytes(chunk.index_offset, chunk.index_length,
                             fmt::format("the message index of the chunk at offset {}", chunk.offset));
    forRecords(bytes, chunk.index_offset, "message index", [&](std::uint8_t op, Cursor& c, std::uint64_t at) {
      if (op != kMessageIndex) return;
      const std::uint16_t ch = c.u16("message index channel");
      const auto entries = c.bytes32("message index entries");
      if (entries.size() % 16 != 0)
        throw InputError(fmt::format("corrupt MCAP message index at offset {}: {} bytes of entries, not a multiple of 16",
                                     at, entries.size()),
                         {file_.name(), 0, ""});
      Cursor e(entries);
      while (!e.done()) {
        const auto t = static_cast<Timestamp>(e.u64("entry"));
        e.u64("entry");
        f(ch, t);
      }
    });
  }

  void indexChunk(ChunkEntry& chunk) {
    if (chunk.index_length != 0) {
      readMessageIndex(chunk, [&](std::uint16_t ch, Timestamp t) { chunk.stat(ch).add(t); });
      return;
    }
    Loaded l;  // no message index: the chunk itself says what it holds
    loadChunk(chunk, l, [](std::uint16_t) { return true; });
    for (const auto& m : l.msgs) chunk.stat(m.channel).add(m.time);
  }

  /// Decompresses `chunk` into l.records and lists its messages on the channels `want` accepts,
  /// sorted by time (stable: stored order within a time).
  template <class Want>
  void loadChunk(const ChunkEntry& chunk, Loaded& l, Want&& want) {
    l.order = chunk.offset;
    l.msgs.clear();
    l.i = 0;
    if (chunk.raw) {
      file_.readInto(chunk.offset, chunk.length, l.records, "messages");
      parseRecords(l, chunk.offset, want, "data section");
      return;
    }
    const std::string where = fmt::format("chunk at offset {}", chunk.offset);
    auto rec = file_.bytes(chunk.offset, chunk.length, where);
    if (rec[0] != kChunk)
      throw InputError(fmt::format("corrupt MCAP file: the chunk index points at offset {}, which holds no Chunk record",
                                   chunk.offset),
                       {file_.name(), 0, ""});
    std::uint64_t len;
    std::memcpy(&len, rec.data() + 1, 8);
    if (len != chunk.length - 9)
      throw InputError(fmt::format("corrupt MCAP {}: its record says {} bytes, its index {}", where, len,
                                   chunk.length - 9),
                       {file_.name(), 0, ""});
    Cursor c(std::span<const std::uint8_t>(rec).subspan(9));
    std::uint64_t usize = 0;
    std::uint32_t crc = 0;
    std::string compression;
    std::span<const std::uint8_t> data;
    try {
      c.u64("start");
      c.u64("end");
      usize = c.u64("uncompressed size");
      crc = c.u32("crc");
      compression = c.str("compression");
      data = c.take(c.u64("records length"), "records");
    } catch (const Overrun& o) {
      throw InputError(fmt::format("corrupt MCAP {}: {}", where, o.what), {file_.name(), 0, ""});
    }
    if (usize > kMaxChunkBytes)
      throw InputError(fmt::format("corrupt MCAP {}: it claims {} bytes uncompressed, more than the {} this reader "
                                   "accepts",
                                   where, usize, kMaxChunkBytes),
                       {file_.name(), 0, ""});
    if (compression.empty()) {
      if (data.size() != usize)
        throw InputError(fmt::format("corrupt MCAP {}: {} bytes of records, its header says {}", where, data.size(), usize),
                         {file_.name(), 0, ""});
      l.records.assign(data.begin(), data.end());
    } else if (compression == "zstd" || compression == "lz4") {
      try {
        decompress(compression, data, usize, l.records);
      } catch (const InputError& e) {
        throw InputError(fmt::format("corrupt MCAP {}: {}: {}", where, compression, e.detail()), {file_.name(), 0, ""});
      }
    } else {
      throw InputError(fmt::format("unsupported MCAP chunk compression '{}' in the {} (supported: none, lz4, zstd)",
                                   compression, where),
                       {file_.name(), 0, "compression"});
    }
    if (crc != 0 && crc32(l.records) != crc)
      throw InputError(fmt::format("corrupt MCAP {}: CRC mismatch of its {} uncompressed bytes", where, usize),
                       {file_.name(), 0, ""});
    parseRecords(l, chunk.offset, want, where.c_str());
  }

  template <class Want>
  void parseRecords(Loaded& l, std::uint64_t base, Want&& want, const std::string& where) {
    forRecords(l.records, 0, where.c_str(), [&](std::uint8_t op, Cursor& c, std::uint64_t at) {
      if (op == kMessage) {
        const std::uint16_t ch = c.u16("message channel");
        c.u32("message sequence");
        const auto t = static_cast<Timestamp>(c.u64("message log time"));
        c.u64("message publish time");
        if (channel_topic_.empty() ? !channels_.contains(ch) : channel_topic_[ch] < 0)
          throw InputError(fmt::format("corrupt MCAP {}: the message at offset {} within it names channel {}, which no "
                                       "Channel record declares",
                                       where, at, ch),
                           {file_.name(), 0, ""});
        if (!want(ch)) return;
        const std::size_t pos = static_cast<std::size_t>(at) + 9 + c.pos();
        l.msgs.push_back({t, static_cast<std::uint32_t>(pos), static_cast<std::uint32_t>(c.left()), ch});
      } else if (op == kSchema) {
        readSchema(c);
      } else if (op == kChannel) {
        readChannel(c);
      }
    });
    (void)base;
    std::stable_sort(l.msgs.begin(), l.msgs.end(), [](const MsgRef& a, const MsgRef& b) { return a.time < b.time; });
  }

  /// No summary to go by: every record once, in order; chunks are decompressed to learn their
  /// channels and counts (one at a time).
  void linearScan() {
    chunks_.clear();
    std::uint64_t p = 8;
    const std::uint64_t size = file_.size();
    while (p + 9 <= size) {
      std::uint8_t h[9];
      file_.read(p, 9, h, "record header");
      std::uint64_t len;
      std::memcpy(&len, h + 1, 8);
      if (len > size - p - 9)
        throw InputError(fmt::format("truncated or corrupt MCAP file: the record (opcode 0x{:02x}) at offset {} says {} "
                                     "bytes, only {} are left",
                                     h[0], p, len, size - p - 9),
                         {file_.name(), 0, ""});
      const std::uint8_t op = h[0];
      if (op == kFooter || op == kDataEnd) break;
      if (op == kSchema || op == kChannel) {
        auto body = file_.bytes(p + 9, len, "record");
        Cursor c(body);
        try {
          op == kSchema ? readSchema(c) : readChannel(c);
        } catch (const Overrun& o) {
          throw InputError(fmt::format("corrupt MCAP record at offset {}: {}", p, o.what), {file_.name(), 0, ""});
        }
      } else if (op == kChunk) {
        ChunkEntry e;
        e.offset = p;
        e.length = 9 + len;
        Loaded l;
        loadChunk(e, l, [](std::uint16_t) { return true; });
        for (const auto& m : l.msgs) e.stat(m.channel).add(m.time);
        if (!e.stats.empty()) chunks_.push_back(std::move(e));
      } else if (op == kMessage) {
        if (len < 22)
          throw InputError(fmt::format("corrupt MCAP message at offset {}: {} bytes", p, len), {file_.name(), 0, ""});
        std::uint8_t m[14];
        file_.read(p + 9, 14, m, "message");
        std::uint16_t ch;
        std::uint64_t t;
        std::memcpy(&ch, m, 2);
        std::memcpy(&t, m + 6, 8);
        if (chunks_.empty() || !chunks_.back().raw || chunks_.back().offset + chunks_.back().length != p) {
          ChunkEntry e;
          e.raw = true;
          e.offset = p;
          chunks_.push_back(std::move(e));
        }
        chunks_.back().length += 9 + len;
        chunks_.back().stat(ch).add(static_cast<Timestamp>(t));
      }
      p += 9 + len;
    }
  }

  fs::path path_;
  RandomFile file_;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  std::vector<ChunkEntry> chunks_;
  std::vector<FileTopic> topics_;
  std::vector<int> channel_topic_;
  std::vector<bool> wanted_channel_;
  Timestamp begin_ = 0, end_ = 0;
  std::vector<Candidate> candidates_;
  std::size_t next_candidate_ = 0;
  std::vector<std::unique_ptr<Loaded>> active_;
  std::vector<std::vector<std::uint8_t>> spare_;
};

}  // namespace

std::unique_ptr<StorageFileReader> openMcapFile(const fs::path& path) { return std::make_unique<McapReader>(path); }

}  // namespace dlvins::io::bag::rosbag2
