#include "dlvins/bench/result_store.h"

#include <sqlite3.h>

#include <cmath>

#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::bench {
namespace {

// Columns after id, in this order everywhere (create, insert, select).
constexpr const char* kColumns[] = {
    "run_key",      "config_hash", "config",      "sweep",       "dataset",     "dataset_group",
    "dataset_path", "ground_truth", "gt_format", "align", "max_diff_s", "frontend",    "mode",        "loop",        "axes",        "label",
    "repeat",       "failed",      "failure_reason", "ate_odom_m", "ate_loop_m", "ate_loop_online_m",
    "loop_failure", "rpe_trans_m", "rpe_rot_deg", "path_m",      "fps",         "wall_s",
    "init_time_s",  "frames",      "poses",       "resets",      "stages",      "extract_ms",
    "track_ms",     "frontend_ms", "estimator_ms", "loop_ms",    "frontend_p95_ms", "estimator_p95_ms",
    "exit_code",    "out_dir",     "version",     "machine",     "started_at",  "finished_at"};
constexpr int kColumnCount = sizeof(kColumns) / sizeof(kColumns[0]);

std::string createSql() {
  std::string sql = "CREATE TABLE IF NOT EXISTS runs (id INTEGER PRIMARY KEY AUTOINCREMENT";
  for (const char* c : kColumns) {
    const std::string name = c;
    const bool text = name == "run_key" || name == "config_hash" || name == "config" || name == "sweep" ||
                      name == "dataset" || name == "dataset_group" || name == "dataset_path" || name == "ground_truth" ||
                      name == "gt_format" || name == "align" || name == "frontend" ||
                      name == "mode" || name == "loop" || name == "axes" || name == "label" ||
                      name == "failure_reason" || name == "loop_failure" || name == "stages" || name == "out_dir" ||
                      name == "version" || name == "machine" || name == "started_at" || name == "finished_at";
    const bool integer = name == "repeat" || name == "failed" || name == "frames" || name == "poses" ||
                         name == "resets" || name == "exit_code";
    sql += fmt::format(", {} {}", name, text ? "TEXT" : integer ? "INTEGER" : "REAL");
    if (name == "run_key") sql += " NOT NULL UNIQUE";
  }
  return sql + ")";
}

double stage(const nlohmann::json& stages, const char* name, const char* field) {
  if (!stages.contains(name) || !stages[name].contains(field) || !stages[name][field].is_number()) return NAN;
  return stages[name][field].get<double>();
}

}  // namespace

ResultStore::ResultStore(const std::filesystem::path& file) : ResultStore(file, false) {}

ResultStore ResultStore::openForReading(const std::filesystem::path& file) {
  if (!std::filesystem::is_regular_file(file)) throw InputError("no such results database", {file.string(), 0, "--db"});
  return ResultStore(file, true);
}

ResultStore::ResultStore(const std::filesystem::path& file, bool read_only) : file_(file) {
  if (!read_only && file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  const int flags = read_only ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (sqlite3_open_v2(file.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError(fmt::format("cannot open the results database: {}", why), {file.string(), 0, "--db"});
  }
  sqlite3_busy_timeout(db_, 30000);
  // A file that is not SQLite fails here, on its first read.
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT name FROM sqlite_master WHERE type='table'", -1, &st, nullptr) != SQLITE_OK) {
    const std::string why = sqlite3_errmsg(db_);
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError(fmt::format("not a results database: {}", why), {file.string(), 0, "--db"});
  }
  bool has_meta = false, has_any = false;
  int rc = 0;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    has_any = true;
    if (std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, 0))) == "meta") has_meta = true;
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) {
    const std::string why = sqlite3_errmsg(db_);
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError(fmt::format("not a results database: {}", why), {file.string(), 0, "--db"});
  }
  const auto refuse = [&](const std::string& why) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError(why, {file.string(), 0, "--db"});
  };
  if (has_any && !has_meta) refuse("an SQLite file without dlvins's meta table: not a sweep results database");
  if (!has_any) {
    if (read_only) refuse("an empty database: no sweep has written to it");
    exec("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT)", "create meta");
    exec(fmt::format("INSERT INTO meta VALUES ('schema_version', '{}')", kSchemaVersion), "write meta");
    exec("INSERT INTO meta VALUES ('written_by', 'dlvins bench sweep')", "write meta");
    exec(createSql(), "create runs");
    return;
  }
  std::string version;
  if (sqlite3_prepare_v2(db_, "SELECT value FROM meta WHERE key='schema_version'", -1, &st, nullptr) == SQLITE_OK) {
    if (sqlite3_step(st) == SQLITE_ROW) version = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
  }
  if (version != std::to_string(kSchemaVersion))
    refuse(fmt::format("schema version '{}' where this dlvins reads version {}: written by another version; "
                       "start a new database (or re-run the sweep into one)",
                       version, kSchemaVersion));
}

ResultStore::ResultStore(ResultStore&& o) noexcept : file_(std::move(o.file_)), db_(o.db_) { o.db_ = nullptr; }

ResultStore::~ResultStore() {
  if (db_) sqlite3_close(db_);
}

void ResultStore::exec(const std::string& sql, const char* what) const {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string why = err ? err : "unknown";
    sqlite3_free(err);
    throw InputError(fmt::format("{}: {}", what, why), {file_.string(), 0, "--db"});
  }
}

void ResultStore::put(const RunRecord& r) {
  std::string sql = "INSERT OR REPLACE INTO runs (";
  for (int i = 0; i < kColumnCount; ++i) sql += fmt::format("{}{}", i ? "," : "", kColumns[i]);
  sql += ") VALUES (";
  for (int i = 0; i < kColumnCount; ++i) sql += i ? ",?" : "?";
  sql += ")";
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &st, nullptr) != SQLITE_OK)
    throw InputError(fmt::format("prepare: {}", sqlite3_errmsg(db_)), {file_.string(), 0, "--db"});
  int k = 0;
  const auto text = [&](const std::string& v) { sqlite3_bind_text(st, ++k, v.c_str(), -1, SQLITE_TRANSIENT); };
  const auto real = [&](double v) {
    if (std::isfinite(v))
      sqlite3_bind_double(st, ++k, v);
    else
      sqlite3_bind_null(st, ++k);
  };
  const auto integer = [&](long v) { sqlite3_bind_int64(st, ++k, v); };
  for (const auto& v : {r.run_key, r.config_hash, r.config_json, r.sweep, r.dataset, r.dataset_group, r.dataset_path,
                        r.ground_truth, r.gt_format, r.align})
    text(v);
  real(r.max_diff_s);
  for (const auto& v : {r.frontend, r.mode, r.loop, r.axes, r.label}) text(v);
  integer(r.repeat);
  integer(r.failed ? 1 : 0);
  text(r.failure_reason);
  real(r.ate_odom_m);
  real(r.ate_loop_m);
  real(r.ate_loop_online_m);
  text(r.loop_failure);
  for (const double v : {r.rpe_trans_m, r.rpe_rot_deg, r.path_m, r.fps, r.wall_s, r.init_time_s}) real(v);
  integer(r.frames);
  integer(r.poses);
  integer(r.resets);
  text(r.stages.dump());
  for (const char* s : {"extract", "track", "frontend", "estimator", "loop"}) real(stage(r.stages, s, "mean"));
  real(stage(r.stages, "frontend", "p95"));
  real(stage(r.stages, "estimator", "p95"));
  integer(r.exit_code);
  for (const auto& v : {r.out_dir, r.version, r.machine, r.started_at, r.finished_at}) text(v);
  const int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE)
    throw InputError(fmt::format("cannot write a run: {}", sqlite3_errmsg(db_)), {file_.string(), 0, "--db"});
}

std::set<std::string> ResultStore::keys() const {
  std::set<std::string> out;
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT run_key FROM runs", -1, &st, nullptr) != SQLITE_OK)
    throw InputError(fmt::format("read: {}", sqlite3_errmsg(db_)), {file_.string(), 0, "--db"});
  int rc = 0;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) out.insert(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) throw InputError(fmt::format("read: {}", sqlite3_errmsg(db_)), {file_.string(), 0, "--db"});
  return out;
}

std::vector<RunRecord> ResultStore::all() const {
  std::string sql = "SELECT ";
  for (int i = 0; i < kColumnCount; ++i) sql += fmt::format("{}{}", i ? "," : "", kColumns[i]);
  sql += " FROM runs ORDER BY id";
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &st, nullptr) != SQLITE_OK)
    throw InputError(fmt::format("read: {}", sqlite3_errmsg(db_)), {file_.string(), 0, "--db"});
  std::vector<RunRecord> out;
  int rc = 0;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    nlohmann::json j;
    for (int i = 0; i < kColumnCount; ++i) {
      const std::string name = kColumns[i];
      switch (sqlite3_column_type(st, i)) {
        case SQLITE_INTEGER: j[name] = static_cast<long>(sqlite3_column_int64(st, i)); break;
        case SQLITE_FLOAT: j[name] = sqlite3_column_double(st, i); break;
        case SQLITE_TEXT: j[name] = std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, i))); break;
        default: j[name] = nullptr;
      }
    }
    j["failed"] = j["failed"].is_number() && j["failed"].get<long>() != 0;
    if (j["stages"].is_string()) j["stages"] = nlohmann::json::parse(j["stages"].get<std::string>(), nullptr, false);
    out.push_back(RunRecord::fromJson(j));
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) throw InputError(fmt::format("read: {}", sqlite3_errmsg(db_)), {file_.string(), 0, "--db"});
  return out;
}

}  // namespace dlvins::bench
