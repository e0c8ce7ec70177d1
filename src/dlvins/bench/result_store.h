#pragma once
/// \file
/// A sweep's results in SQLite: one row per finished run (table `runs`), keyed by run_key
/// (configuration hash + dataset + repeat), so an interrupted sweep resumes where it stopped and a
/// second sweep adds its rows. Table `meta` holds the schema version; a database of another
/// version (or not ours) is refused before any run starts.

#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "dlvins/bench/run_task.h"

struct sqlite3;

namespace dlvins::bench {

class ResultStore {
 public:
  static constexpr int kSchemaVersion = 1;

  /// Opens `file`, creating it (and its folder) when missing. InputError naming the file for a
  /// database of another schema version, a file that is not SQLite, or one that cannot be written.
  explicit ResultStore(const std::filesystem::path& file);
  /// Opens an existing database read-only (reports); InputError when missing.
  static ResultStore openForReading(const std::filesystem::path& file);
  ~ResultStore();
  ResultStore(ResultStore&&) noexcept;
  ResultStore(const ResultStore&) = delete;
  ResultStore& operator=(const ResultStore&) = delete;

  /// Inserts the run, or replaces the row with the same run_key.
  void put(const RunRecord& record);
  /// The run keys present.
  std::set<std::string> keys() const;
  /// Every row, in insertion order.
  std::vector<RunRecord> all() const;
  const std::filesystem::path& file() const { return file_; }

 private:
  ResultStore(const std::filesystem::path& file, bool read_only);
  void exec(const std::string& sql, const char* what) const;
  std::filesystem::path file_;
  sqlite3* db_ = nullptr;
};

}  // namespace dlvins::bench
