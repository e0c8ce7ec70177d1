// The sweep file: parsing, checks before any run, the run matrix.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>

#include "dlvins/bench/sweep_spec.h"
#include "dlvins/core/error.h"
#include "support/test_paths.h"

namespace dlvins::bench {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

/// A small EuRoC-layout folder (cam0 list only: what the checks read) and a TUM ground truth.
struct Fixture {
  fs::path dir = testing::makeTempDir("sweep_spec");
  fs::path dataset = dir / "seq";
  fs::path gt = dir / "gt.txt";
  Fixture() {
    std::string list = "#timestamp [ns],filename\n";
    for (int k = 0; k < 10; ++k) {
      const long t = 1000000000L + k * 100000000L;
      list += std::to_string(t) + "," + std::to_string(t) + ".png\n";
      testing::writeFile(dataset / "mav0/cam0/data" / (std::to_string(t) + ".png"), "x");
    }
    testing::writeFile(dataset / "mav0/cam0/data.csv", list);
    writeGt(gt, 0.9, 2.1);
  }
  static void writeGt(const fs::path& p, double t0, double t1) {
    std::string s;
    for (double t = t0; t <= t1 + 1e-9; t += 0.05) s += std::to_string(t) + " 0 0 0 0 0 0 1\n";
    testing::writeFile(p, s);
  }
  fs::path sweep(const std::string& body) {
    return testing::writeFile(dir / "sweep.yaml", "datasets:\n  - name: seq\n    path: seq\n    ground_truth: gt.txt\n" + body);
  }
};

TEST(SweepSpec, TheIssuesExampleGivesSixteenRunsInRepeatMajorOrder) {
  Fixture f;
  const SweepSpec s = readSweep(f.sweep("    max_diff: 0.05\nfrontends: [gftt_lk, xfeat_lk]\nmodes: [mono, stereo]\n"
                                        "repeats: 2\naxes: {tracker.max_features: [160, 256]}\n"));
  ASSERT_EQ(s.datasets.size(), 1u);
  EXPECT_EQ(s.datasets[0].path, f.dataset);  // relative to the sweep file
  EXPECT_DOUBLE_EQ(s.datasets[0].max_diff_s, 0.05);
  EXPECT_EQ(s.datasets[0].first_image_ns, 1000000000L);
  EXPECT_EQ(s.datasets[0].last_image_ns, 1900000000L);
  const std::vector<RunSpec> runs = expandSweep(s);
  ASSERT_EQ(runs.size(), 16u);
  std::set<std::string> cells;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    EXPECT_EQ(runs[i].index, i);
    EXPECT_EQ(runs[i].repeat, i < 8 ? 0 : 1);  // every configuration once before any second repeat
    cells.insert(runs[i].frontend + runs[i].mode + runs[i].axesJson() + std::to_string(runs[i].repeat));
  }
  EXPECT_EQ(cells.size(), 16u);
  EXPECT_EQ(runs[1].axesJson(), R"({"tracker.max_features":"256"})");
  EXPECT_EQ(runs[1].configurationLabel(), "gftt_lk max_features=256");
  EXPECT_THAT(runs[1].assignments(s), ::testing::ElementsAre("tracker.max_features=256"));
}

TEST(SweepSpec, AnUnknownKeyNamesItsLine) {
  Fixture f;
  try {
    readSweep(f.sweep("frontends: [gftt_lk]\nrepeat: 2\n"));
    FAIL() << "accepted an unknown key";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().line, 6);
    EXPECT_EQ(e.where().field, "repeat");
    EXPECT_THAT(e.what(), HasSubstr("unknown key"));
  }
  EXPECT_THROW(readSweep(f.sweep("    maxdiff: 0.05\n")), InputError);  // in a dataset too
}

TEST(SweepSpec, AMissingDatasetOrGroundTruthIsRefused) {
  Fixture f;
  const fs::path p = testing::writeFile(f.dir / "bad.yaml", "datasets:\n  - name: a\n    path: nowhere\n    ground_truth: gt.txt\n");
  try {
    readSweep(p);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "path");
    EXPECT_EQ(e.where().line, 3);
    EXPECT_THAT(e.what(), HasSubstr("no such dataset"));
  }
  const fs::path q = testing::writeFile(f.dir / "bad2.yaml", "datasets:\n  - name: a\n    path: seq\n    ground_truth: none.txt\n");
  EXPECT_THROW(readSweep(q), InputError);
}

TEST(SweepSpec, AGroundTruthThatDoesNotCoverTheImagesIsRefused) {
  Fixture f;
  Fixture::writeGt(f.gt, 1.7, 3.0);  // covers 0.2 s of the 0.9 s of images
  try {
    readSweep(f.sweep(""));
    FAIL() << "accepted a ground truth covering 22 % of the images";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "ground_truth");
    EXPECT_THAT(e.what(), HasSubstr("covers 22 %"));
  }
  Fixture::writeGt(f.gt, 1.3, 3.0);  // 0.6 s of 0.9: enough
  EXPECT_NO_THROW(readSweep(f.sweep("")));
}

TEST(SweepSpec, BadValuesAreRefused) {
  Fixture f;
  EXPECT_THROW(readSweep(f.sweep("modes: [mono, stereo, quad]\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("frontends: [gftt_lk, gftt_lk]\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("frontends: [gftt]\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("repeats: 0\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("timeout_s: -1\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("axes: [1, 2]\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("axes: {tracker.max_features: []}\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("rpe: {delta: 1, unit: km}\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("    align: affine\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("config: [missing.yaml]\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("set: [mode=mono]\n")), InputError);  // the row would say stereo
  EXPECT_THROW(readSweep(f.sweep("set: [estimator.window_size]\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("axes: {frontend: [gftt_lk, xfeat_lk]}\n")), InputError);
  EXPECT_THROW(readSweep(f.sweep("    set: [reader.start_s=3]\n")), InputError);
  const fs::path twice = testing::writeFile(
      f.dir / "twice.yaml",
      "datasets:\n  - {name: a, path: seq, ground_truth: gt.txt}\n  - {name: a, path: seq, ground_truth: gt.txt}\n");
  EXPECT_THROW(readSweep(twice), InputError);
}

TEST(SweepSpec, DatasetFilesAndAddedDatasetsAreAppendedWithTheirOwnRelativePaths) {
  Fixture f;
  // A datasets file in another folder: its paths resolve beside it.
  const fs::path other = f.dir / "other";
  fs::create_directories(other);
  testing::writeFile(other / "more.yaml", "datasets:\n  - {name: again, path: ../seq, ground_truth: ../gt.txt}\n");
  testing::writeFile(other / "extra.yaml", "datasets:\n  - {name: extra, group: mine, path: ../seq, ground_truth: ../gt.txt}\n");
  const fs::path sweep = testing::writeFile(f.dir / "files.yaml", "dataset_files: [other/more.yaml]\nmodes: [mono]\n");
  const SweepSpec s = readSweep(sweep, {other / "extra.yaml"});
  ASSERT_EQ(s.datasets.size(), 2u);
  EXPECT_EQ(s.datasets[0].name, "again");
  EXPECT_EQ(s.datasets[0].path, f.dataset);
  EXPECT_EQ(s.datasets[1].group, "mine");
  EXPECT_EQ(expandSweep(s).size(), 2u);
  // A name already in the sweep, and a sweep without any dataset, are refused.
  EXPECT_THROW(readSweep(sweep, {other / "more.yaml"}), InputError);
  const fs::path none = testing::writeFile(f.dir / "none.yaml", "modes: [mono]\n");
  try {
    readSweep(none);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no datasets"));
  }
  EXPECT_THROW(readSweep(testing::writeFile(f.dir / "missing.yaml", "dataset_files: [nope.yaml]\n")), InputError);
}

}  // namespace
}  // namespace dlvins::bench
