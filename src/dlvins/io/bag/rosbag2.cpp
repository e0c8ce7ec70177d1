// rosbag2 bags without rosbag2: a folder with metadata.yaml and its storage files (sqlite3 .db3 or
// MCAP .mcap; split bags: several files, merged into one time-ordered stream), or one storage
// file alone. The storage formats live in io/bag/rosbag2/.
#include <zstd.h>

#include <algorithm>
#include <limits>
#include <map>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/io/bag/rosbag2/metadata.h"
#include "dlvins/io/bag/rosbag2/storage.h"

namespace dlvins::io::bag {
namespace fs = std::filesystem;
using rosbag2::FileMessage;
using rosbag2::StorageFileReader;
using rosbag2::StorageFileWriter;

namespace {

std::unique_ptr<StorageFileReader> openStorageFile(const fs::path& file, const std::string& storage_identifier) {
  const auto ext = file.extension();
  if (ext == ".mcap" || (ext != ".db3" && storage_identifier == "mcap")) return rosbag2::openMcapFile(file);
  return rosbag2::openSqliteFile(file);
}

Serialization serializationOf(const std::string& format) {
  return format == "ros1" ? Serialization::ros1 : Serialization::cdr;
}

class Rosbag2Reader final : public BagReader {
 public:
  explicit Rosbag2Reader(const fs::path& path) : path_(path) {
    std::vector<rosbag2::MetadataTopic> listed;
    std::string identifier;
    if (fs::is_directory(path)) {
      const fs::path yaml = path / "metadata.yaml";
      const rosbag2::Metadata m = rosbag2::readMetadata(yaml);
      identifier = m.storage_identifier;
      if (!m.compression_mode.empty() && m.compression_mode != "NONE") {
        if (m.compression_mode == "MESSAGE" && m.compression_format == "zstd") {
          message_zstd_ = true;
        } else if (m.compression_mode == "FILE") {
          throw InputError(fmt::format("compression_mode FILE (whole storage files compressed with '{}') is not "
                                       "supported: decompress the files (zstd -d) and list the plain files in "
                                       "relative_file_paths with compression_mode \"\"",
                                       m.compression_format),
                           {yaml.string(), 0, "compression_mode"});
        } else {
          throw InputError(fmt::format("unsupported compression: mode '{}', format '{}' (supported: none; MESSAGE with "
                                       "zstd)",
                                       m.compression_mode, m.compression_format),
                           {yaml.string(), 0, "compression_mode"});
        }
      }
      for (std::size_t i = 0; i < m.relative_file_paths.size(); ++i) {
        const fs::path rel = m.relative_file_paths[i];
        // Early rosbag2 wrote the paths relative to the bag folder's parent.
        fs::path file = path / rel;
        if (!fs::is_regular_file(file) && fs::is_regular_file(path.parent_path() / rel)) file = path.parent_path() / rel;
        if (!fs::is_regular_file(file) && fs::is_regular_file(path / rel.filename())) file = path / rel.filename();
        if (!fs::is_regular_file(file))
          throw InputError(fmt::format("relative_file_paths names '{}', which is not in the bag folder ({})", rel.string(),
                                       (path / rel).string()),
                           {yaml.string(), m.file_lines[i], "relative_file_paths"});
        files_.push_back(openStorageFile(file, identifier));
      }
      listed = m.topics;
      metadata_total_ = m.message_count;
    } else {
      identifier = path.extension() == ".mcap" ? "mcap" : "sqlite3";
      files_.push_back(openStorageFile(path, identifier));
    }
    storage_ = "rosbag2/" + identifier;

    std::map<std::string, std::size_t> by_name;
    auto topicNamed = [&](const std::string& name, const std::string& type, const std::string& serialization) {
      if (auto it = by_name.find(name); it != by_name.end()) return it->second;
      TopicInfo t;
      t.name = name;
      t.type = type;
      t.serialization = serializationOf(serialization);
      by_name[name] = topics_.size();
      topics_.push_back(std::move(t));
      return topics_.size() - 1;
    };
    for (const auto& t : listed) topicNamed(t.name, t.type, t.serialization_format);
    for (const auto& f : files_) {
      std::vector<std::size_t> map;
      for (const auto& ft : f->topics()) {
        const std::size_t g = topicNamed(ft.name, ft.type, ft.serialization);
        TopicInfo& t = topics_[g];
        if (t.type.empty()) t.type = ft.type;
        if (t.definition.empty()) t.definition = ft.definition;
        if (ft.count > 0) {
          t.first_ns = t.message_count == 0 ? ft.first_ns : std::min(t.first_ns, ft.first_ns);
          t.last_ns = t.message_count == 0 ? ft.last_ns : std::max(t.last_ns, ft.last_ns);
          t.message_count += ft.count;
        }
        map.push_back(g);
      }
      file_topic_.push_back(std::move(map));
    }
    // The storage files are the truth; metadata.yaml that disagrees is reported, not believed.
    std::uint64_t total = 0;
    for (const auto& t : topics_) total += t.message_count;
    for (const auto& l : listed) {
      const auto& t = topics_[by_name[l.name]];
      if (t.message_count != l.message_count)
        spdlog::warn("{}: metadata.yaml says {} messages on {}, its storage files hold {}", path.string(),
                     l.message_count, l.name, t.message_count);
    }
    if (!listed.empty() && total != metadata_total_)
      spdlog::warn("{}: metadata.yaml says {} messages, its storage files hold {}", path.string(), metadata_total_, total);
    select({}, 0, 0);
  }

  const fs::path& path() const override { return path_; }
  std::string storage() const override { return storage_; }
  const std::vector<TopicInfo>& topics() const override { return topics_; }

  void select(const std::vector<std::size_t>& topic_indices, Timestamp begin_ns, Timestamp end_ns) override {
    std::vector<bool> wanted(topics_.size(), topic_indices.empty());
    for (std::size_t i : topic_indices) {
      if (i >= topics_.size())
        throw InputError(fmt::format("topic index {} out of range ({} topics)", i, topics_.size()),
                         {path_.string(), 0, "topic"});
      wanted[i] = true;
    }
    counters_.assign(topics_.size(), 0);
    heads_.assign(files_.size(), std::nullopt);
    state_.assign(files_.size(), State::waiting);
    lower_.assign(files_.size(), std::numeric_limits<Timestamp>::max());
    for (std::size_t f = 0; f < files_.size(); ++f) {
      const auto& ft = files_[f]->topics();
      std::vector<bool> w(ft.size());
      bool before_all = true, any_before = false;
      for (std::size_t i = 0; i < ft.size(); ++i) {
        w[i] = wanted[file_topic_[f][i]];
        if (ft[i].count == 0) continue;
        if (w[i] && ft[i].last_ns >= begin_ns) lower_[f] = std::min(lower_[f], std::max(ft[i].first_ns, begin_ns));
        if (ft[i].first_ns < begin_ns) any_before = true;
        if (ft[i].last_ns >= begin_ns) before_all = false;
      }
      if (before_all) {
        for (std::size_t i = 0; i < ft.size(); ++i) counters_[file_topic_[f][i]] += ft[i].count;
      } else if (any_before) {
        const auto before = files_[f]->countBefore(begin_ns);
        for (std::size_t i = 0; i < ft.size(); ++i) counters_[file_topic_[f][i]] += before[i];
      }
      files_[f]->select(w, begin_ns, end_ns);
    }
  }

  std::optional<BagMessage> next() override {
    // Split files are read one after the other as far as their times allow: a file starts being
    // read (its first chunk decompressed, its query run) only once its first selected message may
    // come next, and lets go of its buffers when it is done, so that memory does not grow with
    // the number of files.
    std::size_t best = files_.size();
    for (;;) {
      best = files_.size();
      for (std::size_t f = 0; f < files_.size(); ++f)
        if (heads_[f] && (best == files_.size() || heads_[f]->time_ns < heads_[best]->time_ns)) best = f;
      std::size_t wake = files_.size();
      for (std::size_t f = 0; f < files_.size() && wake == files_.size(); ++f)
        if (state_[f] == State::waiting &&
            (lower_[f] == std::numeric_limits<Timestamp>::max() || best == files_.size() ||
             lower_[f] <= heads_[best]->time_ns))
          wake = f;
      if (wake == files_.size()) break;
      state_[wake] = State::reading;
      advance(wake);
    }
    if (best == files_.size()) return std::nullopt;
    FileMessage m = std::move(*heads_[best]);
    advance(best);
    BagMessage out;
    out.topic = file_topic_[best][m.topic];
    out.receive_ns = m.time_ns;
    out.index = counters_[out.topic]++;
    out.data = message_zstd_ ? unzstd(m.data, out) : std::move(m.data);
    return out;
  }

 private:
  void advance(std::size_t f) {
    heads_[f] = files_[f]->next();
    if (!heads_[f]) {
      state_[f] = State::done;
      files_[f]->release();
    }
  }

  std::vector<std::uint8_t> unzstd(const std::vector<std::uint8_t>& in, const BagMessage& m) const {
    const auto where = [&] {
      return InputLocation{path_.string(), 0, topics_[m.topic].name};
    };
    const unsigned long long n = ZSTD_getFrameContentSize(in.data(), in.size());
    if (n == ZSTD_CONTENTSIZE_ERROR || n == ZSTD_CONTENTSIZE_UNKNOWN || n > (1ull << 30))
      throw InputError(fmt::format("message {}: not a zstd frame with a known size", m.index), where());
    std::vector<std::uint8_t> out(static_cast<std::size_t>(n));
    const std::size_t got = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
    if (ZSTD_isError(got) || got != n)
      throw InputError(fmt::format("message {}: corrupt zstd data", m.index), where());
    return out;
  }

  fs::path path_;
  std::string storage_;
  std::vector<std::unique_ptr<StorageFileReader>> files_;
  std::vector<std::vector<std::size_t>> file_topic_;  ///< per file: its topic -> our topic
  std::vector<TopicInfo> topics_;
  std::uint64_t metadata_total_ = 0;
  bool message_zstd_ = false;
  std::vector<std::uint64_t> counters_;
  enum class State { waiting, reading, done };
  std::vector<std::optional<FileMessage>> heads_;
  std::vector<State> state_;
  std::vector<Timestamp> lower_;  ///< per file: no selected message before this time (max: none at all)
};

class Rosbag2Writer final : public BagWriter {
 public:
  Rosbag2Writer(const fs::path& dir, const BagWriterOptions& options) : dir_(dir), options_(options) {
    const bool mcap = options.storage == "rosbag2/mcap";
    identifier_ = mcap ? "mcap" : "sqlite3";
    if (!mcap && options.storage != "rosbag2/sqlite3")
      throw InputError(fmt::format("unknown rosbag2 storage '{}' (rosbag2/sqlite3, rosbag2/mcap)", options.storage),
                       {dir.string(), 0, "storage"});
    if (mcap ? (options.compression != "none" && options.compression != "lz4" && options.compression != "zstd")
             : options.compression != "none")
      throw InputError(fmt::format("compression '{}' is not available for {} (mcap: none, lz4, zstd; sqlite3: none)",
                                   options.compression, options.storage),
                       {dir.string(), 0, "compression"});
    if (fs::exists(dir) && !(fs::is_directory(dir) && fs::is_empty(dir)))
      throw InputError("the bag folder to create exists and is not empty", {dir.string(), 0, ""});
    fs::create_directories(dir);
  }
  ~Rosbag2Writer() override {
    try {
      close();
    } catch (const std::exception& e) {
      spdlog::error("{}: closing the rosbag2 bag failed: {}", dir_.string(), e.what());
    }
  }

  std::size_t addTopic(const std::string& name, const std::string& type, const std::string& definition) override {
    for (const auto& t : topics_)
      if (t.name == name) throw InputError(fmt::format("topic '{}' added twice", name), {dir_.string(), 0, "topic"});
    topics_.push_back({name, type, definition, 0});
    if (current_) current_->addTopic(topics_.size() - 1, name, type, definition);
    return topics_.size() - 1;
  }

  void write(std::size_t topic, Timestamp receive_ns, const std::vector<std::uint8_t>& data) override {
    if (closed_) throw std::logic_error("Rosbag2Writer::write after close");
    if (topic >= topics_.size())
      throw InputError(fmt::format("topic index {} out of range", topic), {dir_.string(), 0, "topic"});
    if (receive_ns < 0)
      throw InputError(fmt::format("negative receive time {}", receive_ns), {dir_.string(), 0, "topic"});
    if (current_ && options_.split_bytes != 0 && file_bytes_ > 0 && file_bytes_ + data.size() > options_.split_bytes)
      closeFile();
    if (!current_) openFile();
    current_->write(topic, receive_ns, data);
    file_bytes_ += data.size();
    ++topics_[topic].count;
    auto& f = files_.back();
    f.first = std::min(f.first, receive_ns);
    f.last = std::max(f.last, receive_ns);
    ++f.count;
  }

  void close() override {
    if (closed_) return;
    closed_ = true;
    if (!current_) openFile();  // an empty bag still has its (empty) storage file
    closeFile();
    writeFileAtomically(dir_ / "metadata.yaml", rosbag2::formatMetadata(metadata()));
  }

 private:
  struct Topic {
    std::string name, type, definition;
    std::uint64_t count;
  };
  struct File {
    std::string name;
    Timestamp first = std::numeric_limits<Timestamp>::max(), last = std::numeric_limits<Timestamp>::min();
    std::uint64_t count = 0;
  };

  void openFile() {
    const std::string name = fmt::format("{}_{}.{}", dir_.filename().string(), files_.size(),
                                         identifier_ == "mcap" ? "mcap" : "db3");
    const std::string compression = options_.compression;
    current_ = identifier_ == "mcap" ? rosbag2::createMcapFile(dir_ / name, compression, options_.chunk_bytes)
                                     : rosbag2::createSqliteFile(dir_ / name);
    for (std::size_t i = 0; i < topics_.size(); ++i)
      current_->addTopic(i, topics_[i].name, topics_[i].type, topics_[i].definition);
    files_.push_back({name});
    file_bytes_ = 0;
  }
  void closeFile() {
    current_->close(rosbag2::formatMetadata(metadata()));
    current_.reset();
  }

  rosbag2::Metadata metadata() const {
    rosbag2::Metadata m;
    m.version = 8;
    m.storage_identifier = identifier_;
    Timestamp first = std::numeric_limits<Timestamp>::max(), last = std::numeric_limits<Timestamp>::min();
    for (const auto& f : files_) {
      rosbag2::MetadataFile mf;
      mf.path = f.name;
      mf.message_count = f.count;
      mf.starting_ns = f.count ? f.first : std::numeric_limits<Timestamp>::max();
      mf.duration_ns = f.count ? f.last - f.first : 0;
      m.files.push_back(mf);
      m.relative_file_paths.push_back(f.name);
      m.message_count += f.count;
      if (f.count) {
        first = std::min(first, f.first);
        last = std::max(last, f.last);
      }
    }
    m.starting_ns = m.message_count ? first : std::numeric_limits<Timestamp>::max();
    m.duration_ns = m.message_count ? last - first : 0;
    for (const auto& t : topics_) m.topics.push_back({t.name, t.type, "cdr", t.count});
    return m;
  }

  fs::path dir_;
  BagWriterOptions options_;
  std::string identifier_;
  std::vector<Topic> topics_;
  std::vector<File> files_;
  std::unique_ptr<StorageFileWriter> current_;
  std::uint64_t file_bytes_ = 0;
  bool closed_ = false;
};

}  // namespace

std::unique_ptr<BagReader> openRosbag2(const fs::path& path) { return std::make_unique<Rosbag2Reader>(path); }

std::unique_ptr<BagWriter> createRosbag2(const fs::path& path, const BagWriterOptions& options) {
  return std::make_unique<Rosbag2Writer>(path, options);
}

}  // namespace dlvins::io::bag
