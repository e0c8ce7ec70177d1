// The ROS 1 bag reader: our own reader of format 2.0, not Debian's rosbag::Bag / rosbag::View.
//
// Why not the library (librosbag-storage 1.15.15): fed corrupt bags, it crashes instead of
// throwing. A message record's data length broken inside an uncompressed chunk makes it allocate
// that length (2 GB) and segfault; a broken count or offset in an index data record segfaults
// too; a message length shortened inside a chunk is read silently as a shorter message. Errors it
// does throw name neither topic nor message. It also decompresses each chunk into a buffer sized
// by the chunk header's word. So the library writes bags (rosbag1_writer.cpp) and, in the tests,
// is the independent reference that writes and reads bags; reading is done here, with every
// length checked against what is left of its record, chunk or file before anything is allocated,
// and every chunk cross-checked against the bag's index (message counts per connection, times).
//
// Order: chunks sorted by their start time; a chunk is decompressed only when its start time is
// not after the earliest message still pending in the chunks already open, so at most the chunks
// that overlap in time are in memory at once (one or two in a recorded bag). Messages come out in
// (receive time, file position) order. After an InputError from a corrupt chunk, next() goes on
// with the chunks after it (the messages of the corrupt one are lost, not renumbered).

#include <algorithm>
#include <limits>
#include <unordered_map>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/io/bag/rosbag1/rosbag1_format.h"

namespace dlvins::io::bag {
namespace {
using namespace rosbag1;

constexpr std::string_view kMagic = "#ROSBAG V2.0\n";

struct ChunkInfo {
  std::uint64_t pos = 0;         ///< of the chunk record
  Timestamp start = 0, end = 0;  ///< receive times of its first and last message (chunk info)
  std::vector<std::pair<std::size_t, std::uint32_t>> counts;  ///< (topic, messages) of each of its connections
  std::vector<std::pair<std::uint32_t, std::uint32_t>> connection_counts;  ///< (connection id, messages)
  std::uint64_t data_offset = 0;
  std::uint32_t data_len = 0, size = 0;
  std::string compression;
};

struct Pending {
  Timestamp t = 0;
  std::size_t topic = 0;
  std::size_t offset = 0;  ///< of the message data in the chunk's decompressed bytes
  std::uint32_t len = 0;
};

struct OpenChunk {
  const ChunkInfo* info = nullptr;
  std::vector<std::uint8_t> bytes;
  std::vector<Pending> messages;  ///< sorted by time (stable: stored order within a time)
  std::size_t next = 0;
};

class Rosbag1Reader final : public BagReader {
 public:
  explicit Rosbag1Reader(const std::filesystem::path& path) : file_(path), path_(path) {
    readIndex();
    select({}, 0, 0);
  }

  const std::filesystem::path& path() const override { return path_; }
  std::string storage() const override { return "rosbag1"; }
  const std::vector<TopicInfo>& topics() const override { return topics_; }

  void select(const std::vector<std::size_t>& topic_indices, Timestamp begin_ns, Timestamp end_ns) override {
    selected_.assign(topics_.size(), topic_indices.empty());
    for (std::size_t t : topic_indices) {
      if (t >= topics_.size())
        throw InputError(fmt::format("topic index {} out of range ({} topics)", t, topics_.size()),
                         {path_.string(), 0, "topic"});
      selected_[t] = true;
    }
    begin_ = begin_ns;
    end_ = end_ns;
    seen_.assign(topics_.size(), 0);
    open_.clear();
    cursor_ = 0;
    finished_ = false;
  }

  std::optional<BagMessage> next() override {
    while (!finished_) {
      openChunks();
      OpenChunk* best = nullptr;
      for (auto& c : open_) {
        if (best == nullptr) {
          best = &c;
          continue;
        }
        const Pending &a = c.messages[c.next], &b = best->messages[best->next];
        if (a.t < b.t || (a.t == b.t && c.info->pos < best->info->pos)) best = &c;
      }
      if (best == nullptr) break;
      const Pending m = best->messages[best->next++];
      const std::uint64_t index = seen_[m.topic]++;
      if (end_ != 0 && m.t >= end_) break;
      if (selected_[m.topic] && m.t >= begin_) {
        BagMessage out;
        out.topic = m.topic;
        out.receive_ns = m.t;
        out.index = index;
        out.data.assign(best->bytes.begin() + std::ptrdiff_t(m.offset),
                        best->bytes.begin() + std::ptrdiff_t(m.offset + m.len));
        if (best->next == best->messages.size()) dropExhausted();
        return out;
      }
      if (best->next == best->messages.size()) dropExhausted();
    }
    finished_ = true;
    open_.clear();
    return std::nullopt;
  }

 private:
  Timestamp earliestPending() const {
    Timestamp t = std::numeric_limits<Timestamp>::max();
    for (const auto& c : open_) t = std::min(t, c.messages[c.next].t);
    return t;
  }

  void dropExhausted() {
    for (auto& c : open_)
      if (c.next == c.messages.size() && spare_.size() < 4) spare_.push_back(std::move(c.bytes));
    std::erase_if(open_, [](const OpenChunk& c) { return c.next == c.messages.size(); });
  }

  bool holdsSelected(const ChunkInfo& c) const {
    for (const auto& [topic, count] : c.counts)
      if (selected_[topic] && count > 0) return true;
    return false;
  }

  /// Opens every chunk that may hold a message at or before the earliest one pending (or the next
  /// chunk when none is open), skipping chunks with nothing selected or wholly before the
  /// selection's start.
  void openChunks() {
    while (cursor_ < chunks_.size()) {
      const ChunkInfo& c = chunks_[cursor_];
      if (!open_.empty() && c.start > earliestPending()) return;
      if (end_ != 0 && c.start >= end_) {
        cursor_ = chunks_.size();
        return;
      }
      ++cursor_;
      if (!holdsSelected(c)) continue;
      if (c.end < begin_) {
        for (const auto& [topic, count] : c.counts) seen_[topic] += count;
        continue;
      }
      try {
        open_.push_back(openChunk(c));
      } catch (const InputError&) {
        // A next call goes on after the corrupt chunk; its messages still count in the indices.
        for (const auto& [topic, count] : c.counts) seen_[topic] += count;
        throw;
      }
      if (open_.back().messages.empty()) open_.pop_back();
    }
  }

  OpenChunk openChunk(const ChunkInfo& c) const {
    // Where the error is, in the user's terms: the topics of the chunk and the index their messages
    // had reached (approximate when chunks overlap in time).
    std::string field, around;
    for (const auto& [topic, count] : c.counts) {
      if (count == 0) continue;
      if (field.empty()) field = topics_[topic].name;
      around += fmt::format("{}{} from message {}", around.empty() ? "" : ", ", topics_[topic].name, seen_[topic]);
    }
    try {
      return parseChunk(c);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{} (chunk holding {})", e.detail(), around), {path_.string(), 0, field});
    }
  }

  OpenChunk parseChunk(const ChunkInfo& c) const {
    OpenChunk open;
    open.info = &c;
    // Buffers of chunks read before are reused: no zero-filling nor page faults of fresh memory.
    if (!spare_.empty()) {
      open.bytes = std::move(spare_.back());
      spare_.pop_back();
    }
    if (c.compression == "none") {
      if (c.size != c.data_len)
        file_.fail(c.pos, fmt::format("uncompressed chunk of {} bytes, its header says {}", c.data_len, c.size),
                   "size");
      open.bytes.resize(c.data_len);
      file_.read(c.data_offset, open.bytes, "chunk data");
    } else {
      stored_.resize(c.data_len);
      file_.read(c.data_offset, stored_, "chunk data");
      decompressChunk(c.compression, stored_, c.size, file_, c.pos, open.bytes);
    }
    // (time, record offset) of each connection's messages, to check against its index data.
    std::unordered_map<std::uint32_t, std::vector<std::pair<Timestamp, std::uint32_t>>> found;
    std::size_t pos = 0;
    while (pos < open.bytes.size()) {
      const ChunkRecord r = readChunkRecord(open.bytes, pos, file_, c.pos);
      const std::string where = fmt::format("chunk at offset {}, its byte {}", c.pos, pos);
      pos = std::size_t(r.data.data() - open.bytes.data()) + r.data.size();
      if (r.op == Op::connection) continue;
      if (r.op != Op::message_data)
        file_.fail(c.pos, fmt::format("{}: unexpected record op 0x{:02x} in a chunk", where, unsigned(r.op)));
      Timestamp t = 0;
      std::uint32_t conn = 0;
      try {
        conn = r.header.u32("conn", file_, c.pos);
        t = r.header.time("time", file_, c.pos);
      } catch (const InputError& e) {
        file_.fail(c.pos, where + ": " + withoutOffset(e.detail()));
      }
      const auto topic = connection_topic_.find(conn);
      if (topic == connection_topic_.end())
        file_.fail(c.pos, fmt::format("{}: message of connection {}, which the index does not declare", where, conn));
      if (t < c.start || t > c.end)
        file_.fail(c.pos,
                   fmt::format("{}: message time {} ns outside the chunk's [{}, {}] ns", where, t, c.start, c.end),
                   topics_[topic->second].name);
      found[conn].emplace_back(t, std::uint32_t(r.offset));
      open.messages.push_back(
          {t, topic->second, std::size_t(r.data.data() - open.bytes.data()), std::uint32_t(r.data.size())});
    }
    std::size_t declared = 0;
    for (const auto& [conn, count] : c.connection_counts) {
      declared += count;
      if (found[conn].size() != count)
        file_.fail(c.pos,
                   fmt::format("chunk holds {} messages of connection {} ({}), its index says {}", found[conn].size(),
                               conn, topics_[connection_topic_.at(conn)].name, count),
                   topics_[connection_topic_.at(conn)].name);
    }
    checkAgainstIndex(c, found);
    if (declared != open.messages.size())
      file_.fail(c.pos, fmt::format("chunk holds {} messages, its index says {}", open.messages.size(), declared));
    std::stable_sort(open.messages.begin(), open.messages.end(),
                     [](const Pending& a, const Pending& b) { return a.t < b.t; });
    return open;
  }

  /// Every message's time and place in the chunk must be those of the index data records after it
  /// (a flipped time or length inside an uncompressed chunk is found here, not read as valid).
  void checkAgainstIndex(
      const ChunkInfo& c,
      std::unordered_map<std::uint32_t, std::vector<std::pair<Timestamp, std::uint32_t>>>& found) const {
    std::uint64_t pos = c.data_offset + c.data_len;
    for (std::size_t i = 0; i < c.connection_counts.size(); ++i) {
      const RecordRef r = readRecord(file_, pos, file_.size());
      if (r.op != Op::index_data) file_.fail(r.offset, "expected an index data record after the chunk");
      const std::uint32_t conn = r.header.u32("conn", file_, r.offset);
      const auto& messages = found[conn];
      if (r.data_len != messages.size() * 12)
        file_.fail(r.offset, fmt::format("index data of connection {} has {} bytes for {} messages", conn, r.data_len,
                                         messages.size()));
      std::vector<std::uint8_t> data(r.data_len);
      file_.read(r.data_offset, data, "index data");
      for (std::size_t k = 0; k < messages.size(); ++k) {
        const Timestamp t = Timestamp(loadU32(data.data() + 12 * k)) * 1000000000 + loadU32(data.data() + 12 * k + 4);
        const std::uint32_t offset = loadU32(data.data() + 12 * k + 8);
        if (t != messages[k].first || offset != messages[k].second)
          file_.fail(c.pos,
                     fmt::format("message {} of connection {} in the chunk (time {} ns, at its byte {}) is not "
                                 "where the index puts it (time {} ns, byte {})",
                                 k, conn, messages[k].first, messages[k].second, t, offset),
                     topics_[connection_topic_.at(conn)].name);
      }
      pos = r.end();
    }
  }

  void readIndex() {
    std::vector<std::uint8_t> magic(kMagic.size());
    if (file_.size() < magic.size()) file_.fail(0, "not a ROS 1 bag: the file is too short for '#ROSBAG V2.0'");
    file_.read(0, magic, "version line");
    const std::string_view line(reinterpret_cast<const char*>(magic.data()), magic.size());
    if (line != kMagic) {
      if (line.starts_with("#ROSBAG V"))
        file_.fail(
            0, fmt::format("unsupported ROS bag version '{}' (format 2.0 is read)", line.substr(0, line.find('\n'))));
      file_.fail(0, "not a ROS 1 bag: it does not start with '#ROSBAG V2.0'");
    }
    const RecordRef header = readRecord(file_, kMagic.size(), file_.size());
    if (header.op != Op::bag_header) file_.fail(header.offset, "the first record is not the bag header");
    const std::uint64_t index_pos = header.header.u64("index_pos", file_, header.offset);
    const std::uint32_t conn_count = header.header.u32("conn_count", file_, header.offset);
    const std::uint32_t chunk_count = header.header.u32("chunk_count", file_, header.offset);
    if (index_pos == 0)
      file_.fail(header.offset, "the bag has no index (its recording was not closed); `rosbag reindex` mends it");
    if (index_pos < header.end() || index_pos >= file_.size())
      file_.fail(header.offset, fmt::format("index position {} outside the file's data [{}, {}): truncated bag",
                                            index_pos, header.end(), file_.size()));

    // The index section: connection records, then chunk info records, to the end of the file.
    std::vector<std::uint32_t> connection_ids;
    for (std::uint64_t pos = index_pos; pos < file_.size();) {
      const RecordRef r = readRecord(file_, pos, file_.size());
      if (r.op == Op::connection) {
        readConnection(r);
        connection_ids.push_back(r.header.u32("conn", file_, r.offset));
      } else if (r.op == Op::chunk_info) {
        readChunkInfo(r, index_pos);
      } else {
        file_.fail(r.offset, fmt::format("unexpected record op 0x{:02x} in the index section", unsigned(r.op)));
      }
      pos = r.end();
    }
    if (connection_ids.size() != conn_count || chunks_.size() != chunk_count)
      file_.fail(header.offset,
                 fmt::format("the bag header declares {} connections and {} chunks, its index holds {} and {}",
                             conn_count, chunk_count, connection_ids.size(), chunks_.size()));
    spanned_.assign(topics_.size(), false);
    for (ChunkInfo& c : chunks_) readChunkIndex(c, index_pos);
    std::sort(chunks_.begin(), chunks_.end(), [](const ChunkInfo& a, const ChunkInfo& b) {
      return a.start < b.start || (a.start == b.start && a.pos < b.pos);
    });
  }

  void readConnection(const RecordRef& r) {
    const std::uint32_t conn = r.header.u32("conn", file_, r.offset);
    const std::string& topic = r.header.string("topic", file_, r.offset);
    if (connection_topic_.count(conn) != 0) file_.fail(r.offset, fmt::format("connection {} declared twice", conn));
    std::vector<std::uint8_t> data(r.data_len);
    file_.read(r.data_offset, data, "connection header");
    const RecordHeader fields = parseHeader(data, file_, r.data_offset);
    std::size_t index = topics_.size();
    for (std::size_t i = 0; i < topics_.size(); ++i)
      if (topics_[i].name == topic) index = i;
    if (index == topics_.size()) {
      TopicInfo info;
      info.name = topic;
      info.type = fields.string("type", file_, r.data_offset);
      info.serialization = Serialization::ros1;
      if (const std::string* def = fields.find("message_definition")) info.definition = *def;
      if (const std::string* md5 = fields.find("md5sum")) info.md5sum = *md5;
      topics_.push_back(std::move(info));
    }
    connection_topic_[conn] = index;
  }

  void readChunkInfo(const RecordRef& r, std::uint64_t index_pos) {
    ChunkInfo c;
    if (r.header.u32("ver", file_, r.offset) != 1) file_.fail(r.offset, "chunk info version is not 1");
    c.pos = r.header.u64("chunk_pos", file_, r.offset);
    c.start = r.header.time("start_time", file_, r.offset);
    c.end = r.header.time("end_time", file_, r.offset);
    const std::uint32_t count = r.header.u32("count", file_, r.offset);
    if (c.pos < kMagic.size() || c.pos >= index_pos)
      file_.fail(r.offset,
                 fmt::format("chunk position {} outside the file's chunks [{}, {})", c.pos, kMagic.size(), index_pos));
    if (c.start > c.end) file_.fail(r.offset, "chunk info start time after its end time");
    if (r.data_len != std::uint64_t(count) * 8)
      file_.fail(r.offset, fmt::format("chunk info of {} connections has {} data bytes (expected {})", count,
                                       r.data_len, std::uint64_t(count) * 8));
    std::vector<std::uint8_t> data(r.data_len);
    file_.read(r.data_offset, data, "chunk info");
    for (std::uint32_t i = 0; i < count; ++i) {
      const std::uint32_t conn = loadU32(data.data() + 8 * i), n = loadU32(data.data() + 8 * i + 4);
      const auto topic = connection_topic_.find(conn);
      if (topic == connection_topic_.end())
        file_.fail(r.offset, fmt::format("chunk info names connection {}, which the index does not declare", conn));
      c.connection_counts.emplace_back(conn, n);
      auto same =
          std::find_if(c.counts.begin(), c.counts.end(), [&](const auto& p) { return p.first == topic->second; });
      if (same == c.counts.end())
        c.counts.emplace_back(topic->second, n);
      else
        same->second += n;
      topics_[topic->second].message_count += n;
    }
    chunks_.push_back(std::move(c));
  }

  /// The chunk record's header and the index data records after it: each message's time, for the
  /// topics' time spans, cross-checked against the chunk info.
  void readChunkIndex(ChunkInfo& c, std::uint64_t index_pos) {
    const RecordRef chunk = readRecord(file_, c.pos, index_pos);
    if (chunk.op != Op::chunk) file_.fail(c.pos, "the chunk info points at a record that is not a chunk");
    c.compression = chunk.header.string("compression", file_, c.pos);
    c.size = chunk.header.u32("size", file_, c.pos);
    c.data_offset = chunk.data_offset;
    c.data_len = chunk.data_len;
    std::uint64_t pos = chunk.end();
    for (std::size_t i = 0; i < c.connection_counts.size(); ++i) {
      const RecordRef r = readRecord(file_, pos, index_pos);
      if (r.op != Op::index_data)
        file_.fail(r.offset, fmt::format("expected the index data of the chunk at offset {}, found op 0x{:02x}", c.pos,
                                         unsigned(r.op)));
      if (r.header.u32("ver", file_, r.offset) != 1) file_.fail(r.offset, "index data version is not 1");
      const std::uint32_t conn = r.header.u32("conn", file_, r.offset);
      const std::uint32_t count = r.header.u32("count", file_, r.offset);
      const auto declared = std::find_if(c.connection_counts.begin(), c.connection_counts.end(),
                                         [&](const auto& p) { return p.first == conn; });
      if (declared == c.connection_counts.end() || declared->second != count)
        file_.fail(r.offset,
                   fmt::format("index data of connection {} ({} messages) disagrees with the chunk info of the "
                               "chunk at offset {}",
                               conn, count, c.pos));
      if (r.data_len != std::uint64_t(count) * 12)
        file_.fail(r.offset, fmt::format("index data of {} messages has {} bytes (expected {})", count, r.data_len,
                                         std::uint64_t(count) * 12));
      std::vector<std::uint8_t> data(r.data_len);
      file_.read(r.data_offset, data, "index data");
      TopicInfo& topic = topics_[connection_topic_.at(conn)];
      for (std::uint32_t k = 0; k < count; ++k) {
        const std::uint32_t sec = loadU32(data.data() + 12 * k), nsec = loadU32(data.data() + 12 * k + 4);
        const Timestamp t = Timestamp(sec) * 1000000000 + nsec;
        if (nsec >= 1000000000u || t < c.start || t > c.end)
          file_.fail(r.offset,
                     fmt::format("index data entry {} has time {}.{:09d}, outside its chunk's span", k, sec, nsec),
                     topic.name);
        const std::size_t ti = connection_topic_.at(conn);
        if (!spanned_[ti] || t < topic.first_ns) topic.first_ns = t;
        if (!spanned_[ti] || t > topic.last_ns) topic.last_ns = t;
        spanned_[ti] = true;
      }
      pos = r.end();
    }
  }

  BagFile file_;
  std::filesystem::path path_;
  std::vector<TopicInfo> topics_;
  std::vector<bool> spanned_;
  std::unordered_map<std::uint32_t, std::size_t> connection_topic_;
  std::vector<ChunkInfo> chunks_;  ///< sorted by (start time, position)

  std::vector<bool> selected_;
  Timestamp begin_ = 0, end_ = 0;
  std::vector<std::uint64_t> seen_;  ///< messages of each topic passed so far, in time order
  std::vector<OpenChunk> open_;
  mutable std::vector<std::uint8_t> stored_;              ///< a compressed chunk as read
  mutable std::vector<std::vector<std::uint8_t>> spare_;  ///< buffers of chunks done with
  std::size_t cursor_ = 0;
  bool finished_ = false;
};

}  // namespace

std::unique_ptr<BagReader> openRosbag1(const std::filesystem::path& path) {
  return std::make_unique<Rosbag1Reader>(path);
}

}  // namespace dlvins::io::bag
