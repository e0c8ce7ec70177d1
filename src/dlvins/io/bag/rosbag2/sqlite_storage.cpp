// rosbag2's sqlite3 storage: tables `topics` and `messages` (and, from schema 3 on, `schema`,
// `metadata`, `message_definitions`), messages read in (timestamp, id) order through the
// timestamp index.
#include <sqlite3.h>

#include <fstream>
#include <map>
#include <set>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/io/bag/rosbag2/storage.h"

namespace dlvins::io::bag::rosbag2 {
namespace fs = std::filesystem;
namespace {

class Db {
 public:
  Db(const fs::path& path, bool write) : file_(path.string()) {
    const int flags = write ? (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) : SQLITE_OPEN_READONLY;
    if (sqlite3_open_v2(file_.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
      const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);
      db_ = nullptr;
      throw InputError(fmt::format("cannot open the sqlite3 database: {}", why), {file_, 0, ""});
    }
  }
  ~Db() { sqlite3_close(db_); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  sqlite3* get() const { return db_; }
  const std::string& file() const { return file_; }
  [[noreturn]] void fail(const std::string& what, const std::string& field = "") const {
    throw InputError(fmt::format("{}: {}", what, sqlite3_errmsg(db_)), {file_, 0, field});
  }
  void exec(const std::string& sql) const {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string why = err ? err : "?";
      sqlite3_free(err);
      throw InputError(fmt::format("sqlite3 statement failed ({}): {}", sql.substr(0, 60), why), {file_, 0, ""});
    }
  }
  bool hasTable(const std::string& name) const {
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db_, "SELECT 1 FROM sqlite_master WHERE type='table' AND name=?", -1, &st, nullptr);
    sqlite3_bind_text(st, 1, name.c_str(), -1, SQLITE_TRANSIENT);
    const bool found = sqlite3_step(st) == SQLITE_ROW;
    sqlite3_finalize(st);
    return found;
  }

 private:
  std::string file_;
  sqlite3* db_ = nullptr;
};

class Stmt {
 public:
  Stmt(const Db& db, const std::string& sql) : db_(&db) {
    if (sqlite3_prepare_v2(db.get(), sql.c_str(), -1, &st_, nullptr) != SQLITE_OK)
      db.fail(fmt::format("not a rosbag2 sqlite3 file (query '{}' failed)", sql.substr(0, 70)));
  }
  ~Stmt() { sqlite3_finalize(st_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  sqlite3_stmt* get() const { return st_; }
  /// true on a row, false when done; InputError (with `what`) on a failure such as a corrupt page.
  bool step(const std::string& what) {
    const int rc = sqlite3_step(st_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    db_->fail(what);
  }
  std::string text(int col) const {
    const auto* p = sqlite3_column_text(st_, col);
    return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(sqlite3_column_bytes(st_, col)))
             : std::string();
  }

 private:
  const Db* db_;
  sqlite3_stmt* st_ = nullptr;
};

/// A truncated database file is otherwise only noticed on the first page read past its end (or
/// not at all, when those pages held only messages): the header's page count says how long it is.
void checkNotTruncated(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char h[100] = {};
  in.read(reinterpret_cast<char*>(h), sizeof h);
  const auto size = fs::file_size(path);
  if (in.gcount() < 100 || std::string(reinterpret_cast<char*>(h), 15) != "SQLite format 3")
    throw InputError(fmt::format("not an sqlite3 database ({} bytes, no 'SQLite format 3' header)", size),
                     {path.string(), 0, ""});
  auto be32 = [&](int o) {
    return (std::uint32_t{h[o]} << 24) | (std::uint32_t{h[o + 1]} << 16) | (std::uint32_t{h[o + 2]} << 8) | h[o + 3];
  };
  std::uint64_t page = (std::uint64_t{h[16]} << 8) | h[17];
  if (page == 1) page = 65536;
  const std::uint32_t pages = be32(28);
  const bool count_valid = be32(92) == be32(24) && pages != 0;
  if (count_valid && !fs::exists(fs::path(path.string() + "-wal")) && size < page * pages)
    throw InputError(fmt::format("truncated sqlite3 database: its header says {} pages of {} bytes ({} bytes), the file "
                                 "has {} bytes",
                                 pages, page, page * pages, size),
                     {path.string(), 0, ""});
}

class SqliteReader final : public StorageFileReader {
 public:
  explicit SqliteReader(const fs::path& path) : path_(path), db_((checkNotTruncated(path), path), false) {
    if (!db_.hasTable("topics") || !db_.hasTable("messages"))
      throw InputError("not a rosbag2 sqlite3 file: no 'topics' and 'messages' tables", {db_.file(), 0, ""});
    std::map<std::string, std::string> definitions;
    if (db_.hasTable("message_definitions")) {
      Stmt st(db_, "SELECT topic_type, encoded_message_definition FROM message_definitions");
      while (st.step("reading message_definitions")) definitions[st.text(0)] = st.text(1);
    }
    Stmt st(db_, "SELECT id, name, type, serialization_format FROM topics ORDER BY id");
    while (st.step("reading topics")) {
      FileTopic t;
      t.name = st.text(1);
      t.type = st.text(2);
      t.serialization = st.text(3);
      if (auto it = definitions.find(t.type); it != definitions.end()) t.definition = it->second;
      ids_.push_back(sqlite3_column_int64(st.get(), 0));
      topics_.push_back(std::move(t));
    }
    Stmt counts(db_, "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) FROM messages GROUP BY topic_id");
    while (counts.step("counting messages")) {
      const std::int64_t id = sqlite3_column_int64(counts.get(), 0);
      const std::size_t t = topicOf(id, "counting messages");
      topics_[t].count = static_cast<std::uint64_t>(sqlite3_column_int64(counts.get(), 1));
      topics_[t].first_ns = sqlite3_column_int64(counts.get(), 2);
      topics_[t].last_ns = sqlite3_column_int64(counts.get(), 3);
    }
    select(std::vector<bool>(topics_.size(), true), 0, 0);
  }

  const fs::path& path() const override { return path_; }
  const std::vector<FileTopic>& topics() const override { return topics_; }

  std::vector<std::uint64_t> countBefore(Timestamp t_ns) override {
    std::vector<std::uint64_t> out(topics_.size(), 0);
    Stmt st(db_, "SELECT topic_id, COUNT(*) FROM messages WHERE timestamp < ? GROUP BY topic_id");
    sqlite3_bind_int64(st.get(), 1, t_ns);
    while (st.step("counting messages before the start time"))
      out[topicOf(sqlite3_column_int64(st.get(), 0), "counting messages")] =
          static_cast<std::uint64_t>(sqlite3_column_int64(st.get(), 1));
    return out;
  }

  void select(const std::vector<bool>& wanted, Timestamp begin_ns, Timestamp end_ns) override {
    std::string in;
    bool all = true;
    for (std::size_t i = 0; i < topics_.size(); ++i) {
      if (!wanted[i]) {
        all = false;
        continue;
      }
      in += fmt::format("{}{}", in.empty() ? "" : ",", ids_[i]);
    }
    std::string sql = "SELECT topic_id, timestamp, data, id FROM messages WHERE timestamp >= ?1";
    if (end_ns != 0) sql += " AND timestamp < ?2";
    if (!all) sql += fmt::format(" AND topic_id IN ({})", in);
    sql += " ORDER BY timestamp, id";
    query_ = std::make_unique<Stmt>(db_, sql);
    sqlite3_bind_int64(query_->get(), 1, begin_ns);
    if (end_ns != 0) sqlite3_bind_int64(query_->get(), 2, end_ns);
    done_ = false;
  }

  void release() override {
    query_.reset();
    sqlite3_db_release_memory(db_.get());
  }

  std::optional<FileMessage> next() override {
    if (done_ || !query_) return std::nullopt;
    if (!query_->step(fmt::format("reading the messages (after row id {})", last_id_))) {
      done_ = true;
      return std::nullopt;
    }
    sqlite3_stmt* st = query_->get();
    FileMessage m;
    last_id_ = sqlite3_column_int64(st, 3);
    m.topic = topicOf(sqlite3_column_int64(st, 0), fmt::format("message row id {}", last_id_));
    m.time_ns = sqlite3_column_int64(st, 1);
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st, 2));
    const int n = sqlite3_column_bytes(st, 2);
    if (n > 0 && p) m.data.assign(p, p + n);
    if (n > 0 && !p) db_.fail(fmt::format("reading the data of message row id {}", last_id_));
    return m;
  }

 private:
  std::size_t topicOf(std::int64_t id, const std::string& where) const {
    for (std::size_t i = 0; i < ids_.size(); ++i)
      if (ids_[i] == id) return i;
    throw InputError(fmt::format("{}: topic_id {} is not in the topics table", where, id), {db_.file(), 0, "topic_id"});
  }

  fs::path path_;
  Db db_;
  std::vector<FileTopic> topics_;
  std::vector<std::int64_t> ids_;
  std::unique_ptr<Stmt> query_;
  bool done_ = false;
  std::int64_t last_id_ = 0;
};

class SqliteWriter final : public StorageFileWriter {
 public:
  explicit SqliteWriter(const fs::path& path) : db_(path, true) {
    // As rosbag2's sqlite3 plugin (schema version 4) lays the file out.
    db_.exec("PRAGMA journal_mode=MEMORY; PRAGMA synchronous=OFF; PRAGMA page_size=4096;");
    db_.exec(
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL);"
        "INSERT INTO schema (schema_version, ros_distro) VALUES (4, '');"
        "CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,metadata TEXT NOT NULL);"
        "CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,serialization_format TEXT "
        "NOT NULL,offered_qos_profiles TEXT NOT NULL,type_description_hash TEXT NOT NULL);"
        "CREATE TABLE message_definitions(id INTEGER PRIMARY KEY,topic_type TEXT NOT NULL,encoding TEXT NOT "
        "NULL,encoded_message_definition TEXT NOT NULL,type_description_hash TEXT NOT NULL);"
        "CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,timestamp INTEGER NOT NULL, data BLOB "
        "NOT NULL);"
        "CREATE INDEX timestamp_idx ON messages (timestamp ASC);");
    insert_ = std::make_unique<Stmt>(db_, "INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)");
    db_.exec("BEGIN TRANSACTION");
  }
  ~SqliteWriter() override {
    insert_.reset();
  }

  void addTopic(std::size_t id, const std::string& name, const std::string& type, const std::string& definition) override {
    Stmt st(db_, "INSERT INTO topics (id, name, type, serialization_format, offered_qos_profiles, type_description_hash) "
                 "VALUES (?, ?, ?, 'cdr', '', '')");
    sqlite3_bind_int64(st.get(), 1, static_cast<std::int64_t>(id + 1));
    sqlite3_bind_text(st.get(), 2, name.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st.get(), 3, type.c_str(), -1, SQLITE_TRANSIENT);
    st.step("writing a topic");
    if (types_.insert(type).second) {
      Stmt def(db_, "INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition, "
                    "type_description_hash) VALUES (?, 'ros2msg', ?, '')");
      sqlite3_bind_text(def.get(), 1, type.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(def.get(), 2, definition.c_str(), -1, SQLITE_TRANSIENT);
      def.step("writing a message definition");
    }
  }

  void write(std::size_t topic, Timestamp time_ns, const std::vector<std::uint8_t>& data) override {
    sqlite3_stmt* st = insert_->get();
    sqlite3_reset(st);
    sqlite3_bind_int64(st, 1, static_cast<std::int64_t>(topic + 1));
    sqlite3_bind_int64(st, 2, time_ns);
    sqlite3_bind_blob64(st, 3, data.data(), data.size(), SQLITE_STATIC);
    insert_->step("writing a message");
    sqlite3_clear_bindings(st);
    pending_ += data.size();
    if (pending_ > (64u << 20)) {  // commit now and then so that the journal stays small
      db_.exec("COMMIT; BEGIN TRANSACTION");
      pending_ = 0;
    }
  }

  void close(const std::string& metadata_yaml) override {
    if (closed_) return;
    closed_ = true;
    insert_.reset();
    Stmt st(db_, "INSERT INTO metadata (metadata_version, metadata) VALUES (8, ?)");
    sqlite3_bind_text(st.get(), 1, metadata_yaml.c_str(), -1, SQLITE_TRANSIENT);
    st.step("writing the metadata");
    db_.exec("COMMIT");
  }

 private:
  Db db_;
  std::unique_ptr<Stmt> insert_;
  std::set<std::string> types_;
  std::size_t pending_ = 0;
  bool closed_ = false;
};

}  // namespace

std::unique_ptr<StorageFileReader> openSqliteFile(const fs::path& path) { return std::make_unique<SqliteReader>(path); }
std::unique_ptr<StorageFileWriter> createSqliteFile(const fs::path& path) { return std::make_unique<SqliteWriter>(path); }

}  // namespace dlvins::io::bag::rosbag2
