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
}

}  // namespace
}  // namespace dlvins::config
