#include "dlvins/config/option_registry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dlvins/pipeline/runner.h"
#include "support/test_paths.h"

namespace dlvins::config {
namespace {

using ::testing::HasSubstr;
namespace t = dlvins::testing;

TEST(OptionRegistry, YamlFlattensAndSetOverrides) {
  double sigma = 1.0;
  int cap = 256;
  bool ransac = true;
  std::string name = "gftt_lk";
  OptionRegistry r;
  r.add("estimator.pixel_sigma", &sigma, "");
  r.add("tracker.max_features", &cap, "");
  r.add("tracker.ransac", &ransac, "");
  r.add("frontend", &name, "");
  const auto dir = t::makeTempDir("config");
  r.loadYaml(t::writeFile(dir / "a.yaml", "tracker:\n  max_features: 150\n  ransac: false\nfrontend: aliked_lk\n"));
  EXPECT_EQ(cap, 150);
  EXPECT_FALSE(ransac);
  EXPECT_EQ(name, "aliked_lk");
  r.setAssignment("estimator.pixel_sigma=2.5");
  EXPECT_DOUBLE_EQ(sigma, 2.5);
}

TEST(OptionRegistry, ErrorsNameTheFileLineAndKey) {
  int cap = 256;
  OptionRegistry r;
  r.add("tracker.max_features", &cap, "");
  const auto dir = t::makeTempDir("config");
  const auto bad_key = t::writeFile(dir / "k.yaml", "tracker:\n  max_feature: 150\n");
  try {
    r.loadYaml(bad_key);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, bad_key.string());
    EXPECT_EQ(e.where().line, 2);
    EXPECT_EQ(e.where().field, "tracker.max_feature");
    EXPECT_THAT(e.what(), HasSubstr("did you mean tracker.max_features"));
  }
  const auto bad_value = t::writeFile(dir / "v.yaml", "tracker:\n  max_features: many\n");
  try {
    r.loadYaml(bad_value);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().line, 2);
    EXPECT_THAT(e.what(), HasSubstr("cannot use value 'many'"));
  }
  EXPECT_THROW(r.setAssignment("tracker.max_features"), InputError);
  EXPECT_THROW(r.setAssignment("tracker.max_features=1.5"), InputError);
}

// `include:` loads shared files first (relative to the including file), the file's own keys win;
// a missing file or a cycle names the including file, line and key.
TEST(OptionRegistry, IncludesLoadFirstAndTheirErrorsNameTheIncludingLine) {
  int cap = 256, window = 21;
  bool ransac = true;
  OptionRegistry r;
  r.add("tracker.max_features", &cap, "");
  r.add("tracker.window_px", &window, "");
  r.add("tracker.ransac", &ransac, "");
  const auto dir = t::makeTempDir("config_include");
  t::writeFile(dir / "shared/lk.yaml", "tracker:\n  max_features: 100\n  window_px: 15\n");
  t::writeFile(dir / "shared/no_ransac.yaml", "tracker:\n  ransac: false\n  window_px: 17\n");
  r.loadYaml(t::writeFile(dir / "one.yaml", "include: shared/lk.yaml\ntracker:\n  max_features: 300\n"));
  EXPECT_EQ(cap, 300) << "the file's own key overrides the included one";
  EXPECT_EQ(window, 15);
  r.loadYaml(t::writeFile(dir / "two.yaml", "include: [shared/lk.yaml, shared/no_ransac.yaml]\n"));
  EXPECT_EQ(cap, 100);
  EXPECT_EQ(window, 17) << "later includes override earlier ones";
  EXPECT_FALSE(ransac);
  const auto missing = t::writeFile(dir / "missing.yaml", "tracker:\n  ransac: true\ninclude: nope.yaml\n");
  try {
    r.loadYaml(missing);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, missing.string());
    EXPECT_EQ(e.where().line, 3);
    EXPECT_EQ(e.where().field, "include");
    EXPECT_THAT(e.what(), HasSubstr("nope.yaml"));
  }
  t::writeFile(dir / "cycle_a.yaml", "include: cycle_b.yaml\n");
  t::writeFile(dir / "cycle_b.yaml", "tracker:\n  ransac: true\ninclude: [shared/lk.yaml, cycle_a.yaml]\n");
  try {
    r.loadYaml(dir / "cycle_a.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, (dir / "cycle_b.yaml").string());
    EXPECT_EQ(e.where().line, 3);
    EXPECT_THAT(e.what(), HasSubstr("cycle_a.yaml -> cycle_b.yaml -> cycle_a.yaml"));
  }
  // Errors in a file that includes others keep their own lines.
  const auto typo = t::writeFile(dir / "typo.yaml", "include: shared/lk.yaml\ntracker:\n  window: 9\n");
  try {
    r.loadYaml(typo);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, typo.string());
    EXPECT_EQ(e.where().line, 3);
    EXPECT_EQ(e.where().field, "tracker.window");
  }
  EXPECT_THROW(r.loadYaml(t::writeFile(dir / "dir.yaml", "include: shared\n")), InputError);  // a directory
  EXPECT_THROW(r.loadYaml(t::writeFile(dir / "bad.yaml", "include: {a: 1}\n")), InputError);
}

TEST(RunConfiguration, ComposedFromDatasetFrontendModeFilesAndSet) {
  const auto dir = t::makeTempDir("config");
  t::writeFile(dir / "datasets/d.yaml", "tracker:\n  max_features: 100\nestimator:\n  window_size: 7\n");
  t::writeFile(dir / "frontends/gftt_lk.yaml", "tracker:\n  max_features: 200\n");
  t::writeFile(dir / "modes/stereo.yaml", "estimator:\n  window_size: 9\n");
  const auto extra = t::writeFile(dir / "extra.yaml", "tracker:\n  fb_threshold_px: 0.7\n");
  pipeline::RunOptions o;
  pipeline::composeRunOptions(o, dir, "d", {extra.string()}, {"estimator.window_size=12"});
  EXPECT_EQ(o.tracker.max_features, 200) << "front-end file after dataset file";
  EXPECT_EQ(o.estimator.window_size, 12) << "--set last";
  EXPECT_DOUBLE_EQ(o.tracker.fb_threshold_px, 0.7);
  EXPECT_THROW(pipeline::composeRunOptions(o, dir, "nope", {}, {}), InputError);
  // The project's own configs compose to the defaults the tests and benchmarks use.
  pipeline::RunOptions shipped;
  pipeline::composeRunOptions(shipped, t::sourceDir() / "configs", "euroc", {}, {});
  EXPECT_EQ(shipped.tracker.max_features, 256);
  EXPECT_EQ(shipped.estimator.window_size, 10);
  // Every LK front-end takes the one shared tracker file (configs/trackers/lk.yaml).
  for (const std::string fe : {"gftt_lk", "xfeat_lk", "aliked_lk", "superpoint_lk", "raco_lk"}) {
    pipeline::RunOptions o2;  // sentinels: only the configuration files can set these
    o2.tracker.max_features = -1;
    o2.tracker.min_distance_px = -1.0;
    o2.tracker.stereo_epipolar_px = -1.0;
    pipeline::composeRunOptions(o2, t::sourceDir() / "configs", "euroc", {}, {"frontend=" + fe});
    EXPECT_EQ(o2.tracker.max_features, 256) << fe;
    EXPECT_EQ(o2.tracker.min_distance_px, 30) << fe;
    EXPECT_DOUBLE_EQ(o2.tracker.stereo_epipolar_px, 2.0) << fe;
  }
}

}  // namespace
}  // namespace dlvins::config
