#include "dlvins/config/option_registry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dlvins/config/aggregate_fields.h"
#include "dlvins/estimator/estimator_options.h"
#include "dlvins/frontend/verify/stereo_gate.h"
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
  EXPECT_DOUBLE_EQ(o.lk.fb_threshold_px, 0.7);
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
    o2.lk.stereo_epipolar_px = -1.0;
    o2.verifier.threshold_px = -1.0;
    pipeline::composeRunOptions(o2, t::sourceDir() / "configs", "euroc", {}, {"frontend=" + fe});
    EXPECT_EQ(o2.tracker.max_features, 256) << fe;
    EXPECT_EQ(o2.tracker.min_distance_px, 30) << fe;
    EXPECT_DOUBLE_EQ(o2.lk.stereo_epipolar_px, 2.0) << fe;
    EXPECT_DOUBLE_EQ(o2.verifier.threshold_px, 1.0) << fe;
  }
}

}  // namespace
}  // namespace dlvins::config

namespace dlvins::config {
namespace {

// Every field of every Options struct is described once (an option, a nested struct, or a field
// named as internal): a field added without a description changes the struct's own count.
TEST(OptionDescriptions, EveryFieldOfEveryStructIsDescribed) {
  EXPECT_EQ(describedFieldCount<pipeline::RunOptions>(), aggregateFieldCount<pipeline::RunOptions>());
  EXPECT_EQ(describedFieldCount<io::SourceOptions>(), aggregateFieldCount<io::SourceOptions>());
  EXPECT_EQ(describedFieldCount<io::SourceOptions::Masks>(), aggregateFieldCount<io::SourceOptions::Masks>());
  EXPECT_EQ(describedFieldCount<io::SourceOptions::Topics>(), aggregateFieldCount<io::SourceOptions::Topics>());
  EXPECT_EQ(describedFieldCount<frontend::ExtractorOptions>(), aggregateFieldCount<frontend::ExtractorOptions>());
  EXPECT_EQ(describedFieldCount<frontend::TrackerOptions>(), aggregateFieldCount<frontend::TrackerOptions>());
  EXPECT_EQ(describedFieldCount<frontend::LkOptions>(), aggregateFieldCount<frontend::LkOptions>());
  EXPECT_EQ(describedFieldCount<frontend::VerifierOptions>(), aggregateFieldCount<frontend::VerifierOptions>());
  EXPECT_EQ(describedFieldCount<frontend::StereoGateOptions>(), aggregateFieldCount<frontend::StereoGateOptions>());
  EXPECT_EQ(describedFieldCount<estimator::EstimatorOptions>(), aggregateFieldCount<estimator::EstimatorOptions>());
  EXPECT_EQ(describedFieldCount<estimator::FeatureManagerOptions>(),
            aggregateFieldCount<estimator::FeatureManagerOptions>());
  EXPECT_EQ(describedFieldCount<imu::PreintegrationOptions>(), aggregateFieldCount<imu::PreintegrationOptions>());
  EXPECT_EQ(describedFieldCount<init::SfmOptions>(), aggregateFieldCount<init::SfmOptions>());
  EXPECT_EQ(describedFieldCount<init::AlignmentOptions>(), aggregateFieldCount<init::AlignmentOptions>());
  EXPECT_EQ(describedFieldCount<ImuNoise>(), aggregateFieldCount<ImuNoise>());
  EXPECT_EQ(describedFieldCount<loop::LoopOptions>(), aggregateFieldCount<loop::LoopOptions>());
  EXPECT_EQ(describedFieldCount<frontend::MatcherOptions>(), aggregateFieldCount<frontend::MatcherOptions>());
  EXPECT_EQ(describedFieldCount<pipeline::FaultOptions>(), aggregateFieldCount<pipeline::FaultOptions>());
  // The counter itself, on structs counted by hand.
  EXPECT_EQ(aggregateFieldCount<io::SourceOptions>(), 11u);
  EXPECT_EQ(aggregateFieldCount<imu::PreintegrationOptions>(), 3u);
}

TEST(OptionDescriptions, EveryOptionIsSettableListedAndChecked) {
  pipeline::RunOptions o;
  OptionRegistry r;
  pipeline::registerRunOptions(o, r);
  const std::string listing = r.describe();
  const std::vector<std::string> keys = r.keys();
  EXPECT_GT(keys.size(), 75u);  // 55 were bound by hand before
  for (const std::string key :
       {"tracker.min_distance_px", "extractor.min_distance_px", "extractor.quality_level", "extractor.block_size",
        "tracker.border_px", "tracker.min_tracks", "reader.sync_tolerance_ns", "estimator.min_pnp_points",
        "estimator.sfm.min_inliers", "estimator.features.max_depth_m", "estimator.gravity", "verifier.threshold_px"})
    EXPECT_TRUE(r.has(key)) << key << " (issue 16: unreachable before)";
  for (const auto& key : keys) {
    EXPECT_NE(listing.find("  " + key + " "), std::string::npos) << key;
    // Its own value, as listed, is accepted by --set and keeps the value.
    const std::string before = r.value(key);
    EXPECT_NO_THROW(r.setAssignment(key + "=" + before)) << key;
    EXPECT_EQ(r.value(key), before) << key;
    // A value of the wrong type names the key (strings take any text).
    const bool names_a_part = key.size() > 5 && key.compare(key.size() - 5, 5, ".name") == 0;
    if (key == "source" || key == "frontend" || names_a_part || key.find("model") != std::string::npos ||
        key.find("models_dir") != std::string::npos || key == "matcher.checkpoint" || key == "loop.vocabulary" ||
        key == "loop.dinov2" || key == "loop.vlad" || key == "reader.calibration" ||
        key.rfind("reader.mask.", 0) == 0 || key.rfind("reader.topics.", 0) == 0)  // file paths, topic names: any text
      continue;
    try {
      r.setAssignment(key + "=not-a-value");
      // Only string options with a list of choices get here: validation names the key.
      EXPECT_THROW(r.validate(), InputError) << key;
      r.setAssignment(key + "=" + before);
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().field, key);
      EXPECT_EQ(e.where().file, "--set");
    }
  }
  EXPECT_NO_THROW(r.validate());
  // Limits: one error naming the key and where its value came from.
  r.setAssignment("estimator.window_size=0");
  try {
    r.validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "estimator.window_size");
    EXPECT_EQ(e.where().file, "--set");
    EXPECT_NE(std::string(e.what()).find("must be >= 1, got 0"), std::string::npos) << e.what();
  }
  r.setAssignment("estimator.window_size=10");
  for (const std::string bad :
       {"estimator.max_iterations=-3", "estimator.pixel_sigma=0", "estimator.huber_threshold=-1",
        "estimator.window_size=-1", "estimator.td=1000", "tracker.window_px=20", "estimator.robust_loss=l2",
        "reader.end_s=-1", "estimator.gravity=0,0,0"}) {
    OptionRegistry fresh;
    pipeline::RunOptions p;
    pipeline::registerRunOptions(p, fresh);
    fresh.setAssignment(bad);
    try {
      fresh.validate();
      ADD_FAILURE() << bad << " passed validation";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().field, bad.substr(0, bad.find('='))) << e.what();
    }
  }
  // Cross-field rules name their key too.
  OptionRegistry window;
  pipeline::RunOptions w;
  pipeline::registerRunOptions(w, window);
  window.setAssignment("reader.start_s=5");
  window.setAssignment("reader.end_s=3");
  try {
    window.validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "reader.end_s");
  }
  EXPECT_THROW(r.setAssignment("estimator.windowsize=3"), InputError);
}

TEST(OptionDescriptions, ValidationErrorsNameTheFileAndLine) {
  const auto dir = t::makeTempDir("config_validate");
  const auto file = t::writeFile(dir / "bad.yaml", "estimator:\n  window_size: 4\n  pixel_sigma: 0\n");
  pipeline::RunOptions o;
  OptionRegistry r;
  pipeline::registerRunOptions(o, r);
  r.loadYaml(file);
  try {
    r.validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, file.string());
    EXPECT_EQ(e.where().line, 3);
    EXPECT_EQ(e.where().field, "estimator.pixel_sigma");
  }
  // A vector option from a YAML list.
  r.loadYaml(t::writeFile(dir / "g.yaml", "estimator:\n  pixel_sigma: 1\n  gravity: [0, 0, -9.8]\n"));
  EXPECT_DOUBLE_EQ(o.estimator.gravity.z(), -9.8);
  EXPECT_NO_THROW(r.validate());
}

}  // namespace
}  // namespace dlvins::config
