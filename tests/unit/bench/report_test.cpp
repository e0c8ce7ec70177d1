// Tables from rows: means and spreads over repeats, failures, best / second marks, medians, the
// result store's schema check and round trip.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <sstream>

#include <fmt/format.h>

#include "dlvins/bench/report.h"
#include "dlvins/bench/result_store.h"
#include "dlvins/core/error.h"
#include "support/test_paths.h"

namespace dlvins::bench {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

RunRecord row(const std::string& dataset, const std::string& group, const std::string& mode, const std::string& label,
              int repeat, double ate, bool failed = false) {
  RunRecord r;
  r.dataset = dataset;
  r.dataset_group = group;
  r.mode = mode;
  r.label = label;
  r.frontend = label;
  r.loop = "none";
  r.axes = "{}";
  r.repeat = repeat;
  r.ate_odom_m = ate;
  r.failed = failed;
  if (failed) r.failure_reason = "ATE 0.9 m above 5% of the 1.0 m path";
  r.fps = 40.0 + 2 * repeat;
  r.machine = "test machine";
  r.run_key = fmt::format("{}|{}|{}|{}", dataset, mode, label, repeat);
  r.stages = {{"extract", {{"mean", 2.0}}}, {"track", {{"mean", 3.0}}}, {"frontend", {{"mean", 5.0}}},
              {"estimator", {{"mean", 10.0}}}};
  return r;
}

std::vector<RunRecord> rows() {
  return {row("MH_01", "euroc", "stereo", "gftt_lk", 0, 0.010), row("MH_01", "euroc", "stereo", "gftt_lk", 1, 0.014),
          row("MH_01", "euroc", "stereo", "xfeat_lk", 0, 0.020), row("MH_01", "euroc", "stereo", "xfeat_lk", 1, 0.022),
          row("MH_01", "euroc", "stereo", "aliked_lk", 0, 0.030), row("MH_01", "euroc", "stereo", "aliked_lk", 1, 0.5, true),
          row("V1_01", "euroc", "stereo", "gftt_lk", 0, 0.050), row("V1_01", "euroc", "stereo", "xfeat_lk", 0, 0.040),
          row("V1_01", "euroc", "stereo", "aliked_lk", 0, 0.060), row("V2_01", "euroc", "stereo", "gftt_lk", 0, 0.070),
          row("V2_01", "euroc", "stereo", "xfeat_lk", 0, 0.080), row("V2_01", "euroc", "stereo", "aliked_lk", 0, 0.090),
          row("MH_01", "euroc", "mono", "gftt_lk", 0, 0.100)};
}

TEST(Report, CellsAreTheMeanAndSampleStdOfTheRepeatsThatDidNotFail) {
  const std::vector<Cell> cells = aggregate(rows());
  ASSERT_EQ(cells.size(), 10u);
  EXPECT_EQ(cells[0].configuration, "gftt_lk");
  EXPECT_EQ(cells[0].runs, 2u);
  EXPECT_NEAR(cells[0].ate_mean, 0.012, 1e-12);
  EXPECT_NEAR(cells[0].ate_std, std::sqrt(2 * 0.002 * 0.002), 1e-12);  // sample std of {0.010, 0.014}
  EXPECT_NEAR(cells[0].fps_mean, 41.0, 1e-12);
  EXPECT_EQ(cells[2].configuration, "aliked_lk");
  EXPECT_EQ(cells[2].failed, 1u);
  EXPECT_TRUE(cells[2].isFailure());
  EXPECT_NEAR(cells[2].ate_mean, 0.030, 1e-12);  // the failed repeat's 0.5 m is left out
  EXPECT_FALSE(cells[0].hasLoop());
}

TEST(Report, MarkdownMarksBestSecondFailuresAndMedians) {
  ReportOptions o;
  o.unit = "mm";
  const std::string md = renderReport(rows(), o);
  // MH_01 stereo: gftt 12.0 best, xfeat 21.0 second, aliked failed on a repeat.
  EXPECT_THAT(md, HasSubstr("| MH_01 | **12.0 ± 2.8** | <u>21.0 ± 1.4</u> | × | 100.0 |"));
  // V1_01: xfeat best, gftt second.
  EXPECT_THAT(md, HasSubstr("| V1_01 | <u>50.0</u> | **40.0** | 60.0 | - |"));
  // Median of euroc: gftt {12, 50, 70} -> 50; xfeat {21, 40, 80} -> 40; aliked without the failed MH_01 {60, 90} -> 75.
  // aliked's median is over the 2 of 3 sequences it did not fail on: marked, not ranked.
  EXPECT_THAT(md, HasSubstr("| median euroc | <u>50.0</u> | **40.0** | 75.0 (2/3) | 100.0 |"));
  EXPECT_THAT(md, HasSubstr("| gftt_lk | stereo | 2.0 | 3.0 | 5.0 | 10.0 | - | 40.5 |"));
  EXPECT_THAT(md, HasSubstr("| MH_01 | stereo | aliked_lk | 1 | ATE 0.9 m above 5% of the 1.0 m path |"));
  EXPECT_THAT(md, Not(HasSubstr("loop-closed")));  // no loop closer in these rows
}

TEST(Report, TiesShareTheirMarkAndAChangedConfigurationGetsItsOwnColumn) {
  std::vector<RunRecord> r{row("A", "g", "stereo", "one", 0, 0.010), row("A", "g", "stereo", "two", 0, 0.010),
                           row("A", "g", "stereo", "three", 0, 0.020), row("A", "g", "stereo", "four", 0, 0.030)};
  for (auto& x : r) x.config_hash = "hash_" + x.label;
  // The same label run again with another configuration (an option changed between sweeps).
  RunRecord changed = row("A", "g", "stereo", "four", 1, 0.040);
  changed.config_hash = "otherhash";
  r.push_back(changed);
  ReportOptions o;
  o.unit = "mm";
  const std::string md = renderReport(r, o);
  EXPECT_THAT(md, HasSubstr("| A | **10.0** | **10.0** | <u>20.0</u> | 30.0 | 40.0 |"));
  EXPECT_THAT(md, HasSubstr("stereo four #hash_f"));
  EXPECT_THAT(md, HasSubstr("stereo four #otherh"));
}

TEST(Report, CsvHasOneRowPerCellWithItsFigures) {
  ReportOptions o;
  o.format = "csv";
  const std::string csv = renderReport(rows(), o);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("dataset,group,mode,configuration,runs,failed,ate_odom_mean", 0), 0u);
  std::getline(in, line);
  EXPECT_EQ(line, "MH_01,euroc,stereo,gftt_lk,2,0,0.012,0.00282843,0,,,,41");
  int n = 1;
  while (std::getline(in, line)) ++n;
  EXPECT_EQ(n, 10);
}

TEST(Report, LatexIsStructurallyATable) {
  ReportOptions o;
  o.format = "latex";
  o.standalone = true;
  const std::string tex = renderReport(rows(), o);
  EXPECT_EQ(tex.rfind("\\documentclass", 0), 0u);
  EXPECT_THAT(tex, HasSubstr("\\textbf{0.012 $\\pm$ 0.003}"));
  EXPECT_THAT(tex, HasSubstr("$\\times$"));
  EXPECT_THAT(tex, HasSubstr("gftt\\_lk"));
  int depth = 0;
  for (std::size_t i = 0; i < tex.size(); ++i) {
    if (tex[i] == '\\' && i + 1 < tex.size() && (tex[i + 1] == '{' || tex[i + 1] == '}')) {
      ++i;
      continue;
    }
    depth += tex[i] == '{' ? 1 : tex[i] == '}' ? -1 : 0;
    ASSERT_GE(depth, 0) << "unbalanced braces at " << i;
  }
  EXPECT_EQ(depth, 0);
  // Every row of a tabular has as many cells as its column specification.
  std::size_t pos = 0, tables = 0;
  while ((pos = tex.find("\\begin{tabular}{", pos)) != std::string::npos) {
    const std::size_t open = pos + 16, close = tex.find('}', open);
    const std::size_t columns = close - open;
    const std::size_t end = tex.find("\\end{tabular}", close);
    std::istringstream body(tex.substr(close + 1, end - close - 1));
    for (std::string l; std::getline(body, l);) {
      if (l.empty() || l.rfind("\\hline", 0) == 0) continue;
      if (l.find("\\multicolumn") != std::string::npos) continue;
      std::size_t amps = 0;
      for (std::size_t i = 0; i < l.size(); ++i)
        if (l[i] == '&' && (i == 0 || l[i - 1] != '\\')) ++amps;
      EXPECT_EQ(amps + 1, columns) << l;
    }
    ++tables;
    pos = end;
  }
  EXPECT_GE(tables, 3u);
  EXPECT_EQ(tex.substr(tex.size() - 15), "\\end{document}\n");
}

TEST(ResultStore, RowsRoundTripAndReplaceByKey) {
  const auto dir = testing::makeTempDir("result_store");
  {
    ResultStore store(dir / "r.sqlite");
    for (const auto& r : rows()) store.put(r);
    RunRecord again = rows()[0];
    again.ate_odom_m = 0.011;
    store.put(again);  // same key: replaced, not added
  }
  const ResultStore store = ResultStore::openForReading(dir / "r.sqlite");
  const std::vector<RunRecord> back = store.all();
  ASSERT_EQ(back.size(), rows().size());
  EXPECT_EQ(store.keys().size(), rows().size());
  const auto it = std::find_if(back.begin(), back.end(), [](const RunRecord& r) { return r.run_key == rows()[0].run_key; });
  ASSERT_NE(it, back.end());
  EXPECT_DOUBLE_EQ(it->ate_odom_m, 0.011);
  for (const auto& r : back) EXPECT_EQ(r.failed, r.run_key == rows()[5].run_key) << r.run_key;
  const auto failed = std::find_if(back.begin(), back.end(), [](const RunRecord& r) { return r.failed; });
  ASSERT_NE(failed, back.end());
  EXPECT_EQ(failed->failure_reason, "ATE 0.9 m above 5% of the 1.0 m path");
  EXPECT_TRUE(std::isnan(failed->ate_loop_m));
  EXPECT_DOUBLE_EQ(failed->stages["estimator"]["mean"].get<double>(), 10.0);
}

TEST(ResultStore, ADatabaseOfAnotherSchemaOrNotOursIsRefused) {
  const auto dir = testing::makeTempDir("result_store_bad");
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "old.sqlite").c_str(), &db), SQLITE_OK);
  sqlite3_exec(db, "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT); INSERT INTO meta VALUES ('schema_version', '0');",
               nullptr, nullptr, nullptr);
  sqlite3_close(db);
  try {
    ResultStore s(dir / "old.sqlite");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("schema version '0'"));
  }
  ASSERT_EQ(sqlite3_open((dir / "other.sqlite").c_str(), &db), SQLITE_OK);
  sqlite3_exec(db, "CREATE TABLE t (x INTEGER)", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  EXPECT_THROW(ResultStore(dir / "other.sqlite"), InputError);
  testing::writeFile(dir / "text.sqlite", "this is not a database, just text long enough to be looked at by sqlite\n");
  EXPECT_THROW(ResultStore(dir / "text.sqlite"), InputError);
  EXPECT_THROW(ResultStore::openForReading(dir / "missing.sqlite"), InputError);
}

}  // namespace
}  // namespace dlvins::bench
