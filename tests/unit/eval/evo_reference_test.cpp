// Reproduces every case of ../shared/data/peer_trajectories/evo_reference_ape.json (evo 1.36.5's
// own numbers) and evo's published RPE results, to 1e-6 relative.
#include <fstream>
#include <regex>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dlvins/eval/ate.h"
#include "dlvins/eval/rpe.h"
#include "dlvins/io/trajectory_io.h"
#include "support/test_paths.h"

namespace dlvins::eval {
namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;

fs::path peers() { return t::sharedDir() / "data/peer_trajectories"; }

/// Files in the reference JSON are named relative to data/, to peer_trajectories/ or by bare name.
fs::path resolve(std::string name) {
  const auto ellipsis = name.find("/.../");
  if (ellipsis != std::string::npos) name.replace(ellipsis, 5, "/state_groundtruth_estimate0/");
  for (const fs::path& base : {t::sharedDir() / "data", peers()})
    if (fs::exists(base / name)) return base / name;
  for (const auto& entry : fs::recursive_directory_iterator(peers()))
    if (entry.path().filename() == fs::path(name).filename()) return entry.path();
  ADD_FAILURE() << "cannot resolve " << name;
  return {};
}

nlohmann::json readJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

void expectRelative(double actual, double expected, const std::string& what) {
  EXPECT_NEAR(actual, expected, 1e-6 * std::abs(expected)) << what;
}

double statistic(const ErrorStats& s, const std::string& key) {
  if (key == "rmse") return s.rmse;
  if (key == "mean") return s.mean;
  if (key == "median") return s.median;
  if (key == "std") return s.std;
  if (key == "min") return s.min;
  if (key == "max") return s.max;
  if (key == "sse") return s.sse;
  ADD_FAILURE() << "unknown statistic " << key;
  return 0.0;
}

/// Each named statistic of `s` equals evo's published one to 1e-6 relative.
void expectStatsMatch(const ErrorStats& s, const nlohmann::json& published, std::initializer_list<const char*> keys) {
  for (const char* key : keys) expectRelative(statistic(s, key), published[key], key);
}

TEST(EvoReference, EveryApeCaseMatches) {
  DLVINS_REQUIRE_SHARED();
  const auto cases = readJson(peers() / "evo_reference_ape.json");
  ASSERT_GE(cases.size(), 9u);
  for (const auto& c : cases) {
    const std::string settings = c["settings"];
    const std::string label = c["case"].get<std::string>() + " [" + settings + "]";
    AteOptions o;
    std::smatch m;
    if (std::regex_search(settings, m, std::regex("max_diff=([0-9.]+)"))) o.association.max_diff_s = std::stod(m[1]);
    if (settings.find("Sim3") != std::string::npos) {
      o.align = AlignMode::Sim3;
    } else if (settings.find("SE3") != std::string::npos) {
      o.align = AlignMode::SE3;
    } else {
      ASSERT_NE(settings.find("no alignment"), std::string::npos) << label;
      o.align = AlignMode::None;
    }
    // evo keeps repeated stamps (V102.txt has four); so must we, to compare.
    const io::TrajectoryReadOptions read{io::TrajectoryFormat::Auto, true};
    const io::Trajectory gt = io::readTrajectory(resolve(c["ref"]), read);
    const io::Trajectory est = io::readTrajectory(resolve(c["est"]), read);
    if (settings.find("index association") != std::string::npos) {
      ASSERT_TRUE(gt.index_stamps && est.index_stamps) << label;
    }
    const AteResult r = computeAte(gt, est, o);
    EXPECT_EQ(r.pairs, c["n"].get<std::size_t>()) << label;
    expectRelative(r.stats.rmse, c["rmse"], label + " rmse");
    expectRelative(r.stats.mean, c["mean"], label + " mean");
    expectRelative(r.stats.median, c["median"], label + " median");
    expectRelative(r.stats.max, c["max"], label + " max");
  }
}

TEST(EvoReference, PublishedVinsMonoApeStatsIncludingStdMinSse) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = peers() / "vinsmono_MH_01_kavehsgh";
  const auto published = readJson(dir / "published_ape_stats.json");
  AteOptions o;
  o.association.max_diff_s = 0.1;  // evo_ape ... --t_max_diff 0.1 -va
  const AteResult r = computeAte(io::readTrajectory(dir / "ground_truth_leica_position.tum"),
                                 io::readTrajectory(dir / "vins_tum.txt"), o);
  EXPECT_EQ(r.pairs, 771u);
  EXPECT_NEAR(r.stats.rmse, 0.1403046, 5e-8);
  expectStatsMatch(r.stats, published, {"rmse", "std", "min", "sse"});
}

TEST(EvoReference, PublishedKittiApe) {
  DLVINS_REQUIRE_SHARED();
  const auto dir = peers() / "evo_testdata";
  const auto published = readJson(dir / "published_results/orb_ape/stats.json");
  const AteResult r = computeAte(io::readTrajectory(dir / "KITTI_00_gt.txt"), io::readTrajectory(dir / "KITTI_00_ORB.txt"));
  EXPECT_NEAR(r.stats.rmse, 1.3034497, 5e-8);
  expectStatsMatch(r.stats, published, {"rmse", "mean", "median", "std", "min", "max", "sse"});
}

TEST(EvoReference, PublishedKittiRpeTenMetres) {
  DLVINS_REQUIRE_SHARED();
  // published_results/orb_rpe: "delta = 10.0 (m) using consecutive pairs (not aligned)".
  const auto dir = peers() / "evo_testdata";
  const auto published = readJson(dir / "published_results/orb_rpe/stats.json");
  RpeOptions o;
  o.delta = 10.0;
  o.unit = DeltaUnit::Meters;
  const RpeResult r = computeRpe(io::readTrajectory(dir / "KITTI_00_gt.txt"), io::readTrajectory(dir / "KITTI_00_ORB.txt"), o);
  expectStatsMatch(r.translation, published, {"rmse", "mean", "median", "max", "min", "sse"});
}

TEST(EvoReference, PublishedVinsMonoRpeOneFrame) {
  DLVINS_REQUIRE_SHARED();
  // published_rpe: "delta = 1 (frames) using consecutive pairs (with SE(3) Umeyama alignment)".
  const auto dir = peers() / "vinsmono_MH_01_kavehsgh";
  const auto published = readJson(dir / "published_rpe_stats.json");
  RpeOptions o;
  o.association.max_diff_s = 0.1;
  o.align = AlignMode::SE3;
  const RpeResult r = computeRpe(io::readTrajectory(dir / "ground_truth_leica_position.tum"),
                                 io::readTrajectory(dir / "vins_tum.txt"), o);
  expectStatsMatch(r.translation, published, {"rmse", "mean", "median", "std", "max"});
}

}  // namespace
}  // namespace dlvins::eval
