// dlvins bench sweep / report as a user runs them, on the real clip: the runs table, resume after
// the sweep is killed, the failure rule, bad input stopped before any run.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "support/cli_run.h"
#include "support/slurm_cluster.h"
#include "support/test_paths.h"

namespace dlvins {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

struct Row {
  std::string dataset, frontend, mode, axes, failure_reason, out_dir;
  int repeat = 0, failed = 0;
  double ate = NAN, fps = NAN;
};

std::vector<Row> readRows(const fs::path& db) {
  std::vector<Row> rows;
  sqlite3* h = nullptr;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(h);
    return rows;
  }
  sqlite3_busy_timeout(h, 5000);
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(h,
                         "SELECT dataset, frontend, mode, axes, failure_reason, out_dir, repeat, failed, ate_odom_m, fps "
                         "FROM runs ORDER BY id",
                         -1, &st, nullptr) == SQLITE_OK) {
    while (sqlite3_step(st) == SQLITE_ROW) {
      Row r;
      const auto text = [st](int i) {
        const auto* t = sqlite3_column_text(st, i);
        return t ? std::string(reinterpret_cast<const char*>(t)) : std::string();
      };
      r.dataset = text(0);
      r.frontend = text(1);
      r.mode = text(2);
      r.axes = text(3);
      r.failure_reason = text(4);
      r.out_dir = text(5);
      r.repeat = sqlite3_column_int(st, 6);
      r.failed = sqlite3_column_int(st, 7);
      if (sqlite3_column_type(st, 8) != SQLITE_NULL) r.ate = sqlite3_column_double(st, 8);
      if (sqlite3_column_type(st, 9) != SQLITE_NULL) r.fps = sqlite3_column_double(st, 9);
      rows.push_back(r);
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
  return rows;
}

std::string clipDataset(const std::string& extra = "") {
  const fs::path shared = testing::sharedDir();
  return fmt::format("datasets:\n  - name: clip\n    path: {}\n    ground_truth: {}\n    max_diff: 0.05\n    duration: 5\n{}",
                     (shared / "data/euroc_MH_01_easy_clip").string(),
                     (shared / "data/euroc_gt_tum/MH_01_easy.txt").string(), extra);
}

TEST(SweepCli, RunsTheMatrixResumesAfterAKillAndReports) {
  DLVINS_REQUIRE_SHARED();
  const fs::path dir = testing::makeTempDir("sweep_cli");
  const fs::path sweep = testing::writeFile(
      dir / "sweep.yaml",
      clipDataset() + "frontends: [gftt_lk]\nmodes: [mono, stereo]\nrepeats: 2\naxes: {tracker.max_features: [160, 256]}\n");
  const fs::path db = dir / "results.sqlite";
  // Start the sweep, kill it (SIGKILL, as a lost session would) once two runs are in the database.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const char* env = std::getenv("DLVINS_BINARY");
    const std::string bin = env ? env : DLVINS_BINARY_PATH;
    const std::string log = (dir / "first.log").string();
    freopen(log.c_str(), "w", stderr);
    freopen(log.c_str(), "a", stdout);
    execl(bin.c_str(), bin.c_str(), "bench", "sweep", "--config", sweep.c_str(), "--db", db.c_str(), "--jobs", "2",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t before_kill = 0;
  int status = 0;
  bool exited = false;
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(300)) {
    if (waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      break;
    }
    if (fs::exists(db) && (before_kill = readRows(db).size()) >= 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (!exited) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
  ASSERT_FALSE(exited) << "the sweep ended before it could be killed";
  before_kill = readRows(db).size();
  ASSERT_GE(before_kill, 2u);
  ASSERT_LT(before_kill, 8u) << "all runs finished before the kill: the resume is not tested";

  const testing::CliRun resumed =
      testing::runDlvins(fmt::format("bench sweep --config {} --db {} --jobs 2", sweep.string(), db.string()));
  ASSERT_EQ(resumed.rc, 0) << resumed.out;
  EXPECT_THAT(resumed.out, HasSubstr(fmt::format("{} in the database", before_kill)));
  const std::vector<Row> rows = readRows(db);
  ASSERT_EQ(rows.size(), 8u);
  std::map<std::string, std::vector<double>> by_cell;
  std::set<std::string> seen;
  for (const Row& r : rows) {
    EXPECT_EQ(r.dataset, "clip");
    EXPECT_EQ(r.frontend, "gftt_lk");
    EXPECT_EQ(r.failed, 0) << r.failure_reason;
    EXPECT_TRUE(seen.insert(r.mode + r.axes + std::to_string(r.repeat)).second) << "a run recorded twice";
    EXPECT_GT(r.fps, 0.0);
    // The row's ATE is what `dlvins eval ate` says about the run's own trajectory.
    const testing::CliRun ate = testing::runDlvins(
        fmt::format("eval ate --gt {} --est {}/odometry.tum --max-diff 0.05 --json {}/ate_check.json",
                    (testing::sharedDir() / "data/euroc_gt_tum/MH_01_easy.txt").string(), r.out_dir, r.out_dir));
    ASSERT_EQ(ate.rc, 0) << ate.out;
    std::ifstream in(fs::path(r.out_dir) / "ate_check.json");
    const double rmse = nlohmann::json::parse(in)["rmse"].get<double>();
    EXPECT_NEAR(r.ate, rmse, 1e-12);
    EXPECT_LT(r.ate, 0.05);  // a few cm at most on 5 s of the clip
    by_cell[r.mode + " " + r.axes].push_back(r.ate);
  }
  EXPECT_EQ(by_cell.size(), 4u);
  EXPECT_THAT(fs::path(rows[0].out_dir).string(), HasSubstr((dir / "results_runs").string()));

  // A second sweep over the same file adds nothing; the report's cells are the rows' means.
  const testing::CliRun again =
      testing::runDlvins(fmt::format("bench sweep --config {} --db {}", sweep.string(), db.string()));
  ASSERT_EQ(again.rc, 0) << again.out;
  EXPECT_THAT(again.out, HasSubstr("8 already in"));
  const testing::CliRun md = testing::runDlvins(fmt::format("bench report --db {} --unit mm", db.string()));
  ASSERT_EQ(md.rc, 0) << md.out;
  const auto mean = [](const std::vector<double>& v) { return (v[0] + v[1]) / 2; };
  const std::string header_160 = "stereo gftt_lk max_features=160";
  EXPECT_THAT(md.out, HasSubstr(header_160));
  EXPECT_THAT(md.out, HasSubstr(fmt::format("{:.1f} ±", 1000 * mean(by_cell["stereo {\"tracker.max_features\":\"160\"}"]))));
  EXPECT_THAT(md.out, HasSubstr(fmt::format("{:.1f} ±", 1000 * mean(by_cell["mono {\"tracker.max_features\":\"256\"}"]))));
  EXPECT_THAT(md.out, HasSubstr("Axes (ablation)"));
  EXPECT_THAT(md.out, HasSubstr("| tracker.max_features=160 |"));
  const testing::CliRun tex =
      testing::runDlvins(fmt::format("bench report --db {} --format latex --out {}/t.tex", db.string(), dir.string()));
  ASSERT_EQ(tex.rc, 0) << tex.out;
  EXPECT_TRUE(fs::file_size(dir / "t.tex") > 500);
  // The figures: one per kind, PNG and PDF.
  const testing::CliRun plot = testing::runDlvins(fmt::format("bench plot --db {} --out {}/figs", db.string(), dir.string()));
  ASSERT_EQ(plot.rc, 0) << plot.out;
  for (const char* name : {"ate_stereo_vs_mono", "runtime_stages", "ablation_tracker.max_features", "trajectories_clip"}) {
    for (const char* ext : {".png", ".pdf"}) {
      const fs::path f = dir / "figs" / (std::string(name) + ext);
      ASSERT_TRUE(fs::exists(f)) << f;
      std::ifstream in(f, std::ios::binary);
      std::string magic(4, '\0');
      in.read(magic.data(), 4);
      EXPECT_EQ(magic, std::string(ext) == ".png" ? "\x89PNG" : "%PDF") << f;
    }
  }
}

TEST(SweepCli, TheFailureRuleAndAHungRunAreRecordedAndTheSweepGoesOn) {
  DLVINS_REQUIRE_SHARED();
  const fs::path dir = testing::makeTempDir("sweep_cli_fail");
  const fs::path shared = testing::sharedDir();
  // Without alignment the odometry (its own world frame) is metres off the ground truth's: the
  // paper's rule (ATE above 5 % of the path) marks it failed. The second dataset's runs get a
  // limit they cannot meet and are killed.
  const fs::path sweep = testing::writeFile(
      dir / "sweep.yaml",
      fmt::format("datasets:\n"
                  "  - {{name: unaligned, path: {0}, ground_truth: {1}, max_diff: 0.05, duration: 4, align: none}}\n"
                  "  - {{name: aligned, path: {0}, ground_truth: {1}, max_diff: 0.05, duration: 4}}\n"
                  "modes: [stereo]\n",
                  (shared / "data/euroc_MH_01_easy_clip").string(), (shared / "data/euroc_gt_tum/MH_01_easy.txt").string()));
  const fs::path db = dir / "r.sqlite";
  testing::CliRun r = testing::runDlvins(fmt::format("bench sweep --config {} --db {}", sweep.string(), db.string()));
  ASSERT_EQ(r.rc, 0) << r.out;
  std::vector<Row> rows = readRows(db);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].dataset, "unaligned");
  EXPECT_EQ(rows[0].failed, 1);
  EXPECT_THAT(rows[0].failure_reason, HasSubstr("5"));
  EXPECT_GT(rows[0].ate, 0.5);
  EXPECT_EQ(rows[1].failed, 0) << rows[1].failure_reason;
  const testing::CliRun md = testing::runDlvins(fmt::format("bench report --db {}", db.string()));
  EXPECT_THAT(md.out, HasSubstr("| unaligned | × |"));

  // A per-run time limit far below what a run needs: killed, recorded, the sweep finishes.
  const fs::path hang = testing::writeFile(dir / "hang.yaml", clipDataset("timeout_s: 0.3\nmodes: [mono, stereo]\n"));
  r = testing::runDlvins(fmt::format("bench sweep --config {} --db {}/h.sqlite", hang.string(), dir.string()));
  ASSERT_EQ(r.rc, 0) << r.out;
  rows = readRows(dir / "h.sqlite");
  ASSERT_EQ(rows.size(), 2u);
  for (const Row& row : rows) {
    EXPECT_EQ(row.failed, 1);
    EXPECT_THAT(row.failure_reason, HasSubstr("timed out"));
  }
}

TEST(SweepCli, BadInputStopsBeforeAnyRun) {
  DLVINS_REQUIRE_SHARED();
  const fs::path dir = testing::makeTempDir("sweep_cli_bad");
  const auto expectRefused = [&](const std::string& name, const std::string& body, const std::string& message) {
    const fs::path sweep = testing::writeFile(dir / (name + ".yaml"), body);
    const fs::path db = dir / (name + ".sqlite");
    const testing::CliRun r = testing::runDlvins(fmt::format("bench sweep --config {} --db {}", sweep.string(), db.string()));
    EXPECT_NE(r.rc, 0) << name;
    EXPECT_THAT(r.out, HasSubstr(message)) << name;
    EXPECT_FALSE(fs::exists(dir / (name + "_runs"))) << name << ": a run started";
  };
  expectRefused("axis", clipDataset("axes: {tracker.max_featurez: [100]}\n"), "tracker.max_featurez");
  expectRefused("range", clipDataset("axes: {tracker.max_features: [0]}\n"), "tracker.max_features");
  expectRefused("frontend", clipDataset("frontends: [gftt_lk, sfit_lk]\n"), "unknown front-end 'sfit_lk'");
  expectRefused("loop", clipDataset("loops: [bows]\n"), "no loop closer 'bows'");
  expectRefused("key", clipDataset("mode: [mono]\n"), "unknown key");
  expectRefused("gt",
                fmt::format("datasets:\n  - {{name: c, path: {}, ground_truth: {}}}\n",
                            (testing::sharedDir() / "data/euroc_MH_01_easy_clip").string(),
                            (testing::sharedDir() / "data/euroc_gt_tum/V1_01_easy.txt").string()),
                "covers 0 %");
  // A database of another schema version.
  const fs::path sweep = testing::writeFile(dir / "ok.yaml", clipDataset());
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "old.sqlite").c_str(), &h), SQLITE_OK);
  sqlite3_exec(h, "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT); INSERT INTO meta VALUES ('schema_version', '7');",
               nullptr, nullptr, nullptr);
  sqlite3_close(h);
  const testing::CliRun r =
      testing::runDlvins(fmt::format("bench sweep --config {} --db {}/old.sqlite", sweep.string(), dir.string()));
  EXPECT_NE(r.rc, 0);
  EXPECT_THAT(r.out, HasSubstr("schema version '7'"));
  EXPECT_FALSE(fs::exists(dir / "old_runs"));
}

TEST(SweepCli, TheSlurmEngineGivesTheRowsTheLocalPoolGives) {
  DLVINS_REQUIRE_SHARED();
  const fs::path dir = testing::makeTempDir("sweep_cli_slurm");
  // Sequential runs are repeatable bit for bit: both engines must record the same ATE.
  const fs::path sweep =
      testing::writeFile(dir / "sweep.yaml", clipDataset("modes: [mono, stereo]\nsequential: true\n"));
  const testing::CliRun local =
      testing::runDlvins(fmt::format("bench sweep --config {} --db {}/local.sqlite", sweep.string(), dir.string()));
  ASSERT_EQ(local.rc, 0) << local.out;
  testing::SlurmCluster cluster;
  if (!cluster.ok()) GTEST_SKIP() << "no Slurm cluster here: " << cluster.whyNot();
  const testing::CliRun slurm = testing::runDlvins(
      fmt::format("bench sweep --config {} --db {}/slurm.sqlite --engine slurm", sweep.string(), dir.string()));
  ASSERT_EQ(slurm.rc, 0) << slurm.out << cluster.logTails();
  EXPECT_THAT(slurm.out, HasSubstr("[slurm] job "));
  const std::vector<Row> a = readRows(dir / "local.sqlite"), b = readRows(dir / "slurm.sqlite");
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u) << slurm.out;
  std::map<std::string, double> by_mode;
  for (const Row& r : a) by_mode[r.mode] = r.ate;
  for (const Row& r : b) {
    EXPECT_EQ(r.failed, 0) << r.failure_reason;
    EXPECT_EQ(r.ate, by_mode[r.mode]) << r.mode;
    EXPECT_THAT(r.out_dir, HasSubstr("slurm_runs"));
  }
  // Run again: nothing left to submit.
  const testing::CliRun again = testing::runDlvins(
      fmt::format("bench sweep --config {} --db {}/slurm.sqlite --engine slurm", sweep.string(), dir.string()));
  ASSERT_EQ(again.rc, 0) << again.out;
  EXPECT_THAT(again.out, HasSubstr("2 already in"));
}

}  // namespace
}  // namespace dlvins
