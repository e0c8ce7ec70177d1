// Faults in the data, one per row of issue 21's table, injected into short copies of the real
// EuRoC clip (links to its images, an edited IMU file or image list): each is detected, counted
// with its time, handled by its policy, and never integrated. The runs are sequential (the same
// result every time); trajectories are checked against the clip's ground truth.
#include <algorithm>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dlvins/eval/ate.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/pipeline/runner.h"
#include "support/cli_run.h"
#include "support/test_paths.h"

namespace {

namespace t = dlvins::testing;
namespace fs = std::filesystem;
using dlvins::ImuSample;
using dlvins::Timestamp;
using dlvins::pipeline::RunOptions;
using dlvins::pipeline::RunResult;

fs::path clip() { return t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0"; }

/// The clip's cam0 stamps.
std::vector<Timestamp> cam0Stamps() { return dlvins::io::readEurocImageList(clip() / "cam0").stamps; }

using ImuEdit = std::function<void(std::vector<ImuSample>&, const std::vector<Timestamp>&)>;

struct Fault {
  explicit Fault(int n, ImuEdit edit = {}) : frames(n), imu(std::move(edit)) {}
  int frames;                            ///< the copy's first frames
  ImuEdit imu;                           ///< edits the IMU samples (given the clip's cam0 stamps)
  int cam1_missing = 0;                  ///< cam1's list this many rows shorter
  std::pair<int, int> frames_cut{0, 0};  ///< frames [first, last) removed from both cameras
};

/// A copy of the clip's first frames with `fault` injected.
fs::path faultyClip(const std::string& tag, const Fault& fault) {
  const fs::path dst = t::makeTempDir("data_fault_" + tag) / "seq/mav0";
  for (const std::string cam : {"cam0", "cam1"}) {
    fs::create_directories(dst / cam / "data");
    fs::copy_file(clip() / cam / "sensor.yaml", dst / cam / "sensor.yaml");
    std::ifstream in(clip() / cam / "data.csv");
    std::ofstream out(dst / cam / "data.csv");
    const int rows = fault.frames - (cam == "cam1" ? fault.cam1_missing : 0);
    int row = 0;
    for (std::string line; std::getline(in, line);) {
      if (line.empty() || line[0] == '#') {
        out << line << "\n";
        continue;
      }
      if (row >= rows) break;
      const bool cut = row >= fault.frames_cut.first && row < fault.frames_cut.second;
      ++row;
      if (cut) continue;
      const std::string file = line.substr(line.find(',') + 1);
      fs::create_symlink(clip() / cam / "data" / file, dst / cam / "data" / file);
      out << line << "\n";
    }
  }
  fs::create_directories(dst / "imu0");
  fs::copy_file(clip() / "imu0/sensor.yaml", dst / "imu0/sensor.yaml");
  std::vector<ImuSample> imu = dlvins::io::readEurocImuCsv(clip() / "imu0/data.csv");
  if (fault.imu) fault.imu(imu, cam0Stamps());
  dlvins::io::writeEurocImuCsv(imu, dst / "imu0/data.csv");
  return dst.parent_path();
}

RunOptions options(const std::vector<std::string>& assignments = {}) {
  RunOptions o;
  dlvins::pipeline::composeRunOptions(o, t::sourceDir() / "configs", "euroc", {}, assignments);
  o.sequential = true;
  return o;
}

double ate(const RunResult& r) {
  dlvins::eval::AteOptions ao;
  ao.association.max_diff_s = 0.05;
  const auto result = dlvins::eval::computeAte(
      dlvins::io::readTrajectory(t::sharedDir() / "data/euroc_gt_tum/MH_01_easy.txt"), r.odometry, ao);
  EXPECT_FALSE(result.failed) << result.failure_reason;
  return result.stats.rmse;
}

int count(const RunResult& r, const std::string& kind) {
  const auto it = r.fault_counts.find(kind);
  return it == r.fault_counts.end() ? 0 : it->second;
}

/// No pose further from the first than the clip's hand-held motion allows (a few metres).
void expectPhysical(const RunResult& r) {
  for (std::size_t i = 0; i < r.odometry.size(); ++i)
    ASSERT_LT((r.odometry.poses[i].translation() - r.odometry.poses[0].translation()).norm(), 10.0)
        << "pose " << i << " at " << r.odometry.poses[i].translation().transpose();
}

std::vector<Timestamp> framesWithFault(const RunResult& r, const std::string& kind) {
  std::vector<Timestamp> out;
  for (const auto& f : r.frames)
    if (f.fault == kind) out.push_back(f.t_ns);
  return out;
}

/// The fault-free run of the first `frames` frames (its ATE is the reference of the faulty ones).
const RunResult& cleanRun(int frames) {
  static std::map<int, RunResult> runs;
  if (!runs.count(frames)) runs[frames] = dlvins::pipeline::runPipeline(faultyClip(fmt::format("clean{}", frames), Fault(frames)), options());
  return runs[frames];
}

TEST(DataFaults, AFaultFreeCopyHasNone) {
  DLVINS_REQUIRE_SHARED();
  const RunResult& r = cleanRun(120);
  EXPECT_TRUE(r.fault_counts.empty());
  EXPECT_GT(r.odometry.size(), 80u);
  EXPECT_EQ(r.failures, 0);
  EXPECT_LT(ate(r), 0.01);
}

TEST(DataFaults, AThreeSecondImuGapRestartsWithoutBridgingIt) {
  DLVINS_REQUIRE_SHARED();
  const std::vector<Timestamp> cam0 = cam0Stamps();
  const Timestamp gap_begin = cam0[50], gap_end = cam0[50] + 3'000'000'000;
  Fault fault(200, [&](std::vector<ImuSample>& imu, const std::vector<Timestamp>&) {
                std::erase_if(imu, [&](const ImuSample& s) { return s.t_ns >= gap_begin && s.t_ns < gap_end; });
              });
  const RunResult r = dlvins::pipeline::runPipeline(faultyClip("imu_gap", fault), options());
  EXPECT_EQ(count(r, "imu_gap"), 1);
  EXPECT_EQ(r.failures, 0) << "a gap is the data's fault, not a reset of the estimator";
  EXPECT_TRUE(r.stopped_by_fault.empty());
  ASSERT_EQ(r.faults.size(), 1u);
  EXPECT_GE(r.faults[0].t_ns, gap_end);
  // No pose inside the gap; poses on both sides of it.
  std::size_t before = 0, after = 0;
  for (const Timestamp s : r.odometry.stamps) {
    EXPECT_FALSE(s > gap_begin && s < gap_end) << "a pose in the IMU gap at " << s;
    (s < gap_begin ? before : after) += 1;
  }
  EXPECT_GT(before, 10u);
  EXPECT_GT(after, 30u);
  // The frames between the last sample before the gap and the first after it, each a row of the CSV.
  const auto imu = dlvins::io::readEurocImuCsv(faultyClip("imu_gap_check", fault) / "mav0/imu0/data.csv");
  const auto first_after = std::find_if(imu.begin(), imu.end(), [&](const ImuSample& s) { return s.t_ns >= gap_end; });
  const Timestamp last_before = std::prev(first_after)->t_ns;
  const auto in_gap = std::count_if(cam0.begin(), cam0.begin() + 200,
                                    [&](Timestamp s) { return s > last_before && s < first_after->t_ns; });
  EXPECT_EQ(framesWithFault(r, "imu_gap").size(), static_cast<std::size_t>(in_gap));
  expectPhysical(r);
  // The motion across the gap is unknown (the pose is held there, not dead-reckoned): the ATE
  // may grow by at most the ground-truth displacement across it.
  const double clean = ate(cleanRun(200));
  const auto gt = dlvins::io::readTrajectory(t::sharedDir() / "data/euroc_gt_tum/MH_01_easy.txt");
  const auto at = [&](Timestamp s) {
    const auto it = std::lower_bound(gt.stamps.begin(), gt.stamps.end(), s);
    return gt.poses[static_cast<std::size_t>(it - gt.stamps.begin())].translation();
  };
  const double moved = (at(cam0[114]) - at(cam0[49])).norm();
  const double faulty = ate(r);
  std::printf("3 s IMU gap: ATE %.4f m (fault-free %.4f m, moved %.3f m across the gap)\n", faulty, clean, moved);
  EXPECT_LT(faulty, clean + moved);
  // Before the fix the gap was integrated: 3.6 m ATE on a 1.1 m path.
  EXPECT_LT(faulty, 0.1);
}

TEST(DataFaults, AnImuClockJumpStopsTheRunKeepingThePosesBeforeIt) {
  DLVINS_REQUIRE_SHARED();
  const Timestamp jump_at = cam0Stamps()[60];
  Fault fault(120, [&](std::vector<ImuSample>& imu, const std::vector<Timestamp>&) {
                for (auto& s : imu)
                  if (s.t_ns >= jump_at) s.t_ns += 3600'000'000'000;
              });
  const fs::path seq = faultyClip("clock_jump", fault);
  RunResult r = dlvins::pipeline::runPipeline(seq, options());
  EXPECT_EQ(count(r, "imu_clock_jump"), 1);
  EXPECT_NE(r.stopped_by_fault.find("imu_clock_jump"), std::string::npos) << r.stopped_by_fault;
  EXPECT_EQ(r.failures, 0);
  ASSERT_GT(r.odometry.size(), 10u);
  EXPECT_LT(r.odometry.stamps.back(), jump_at);
  EXPECT_LT(ate(r), 0.01);
  // Restart instead: the frames after the jump have no IMU on their clock: none is estimated.
  r = dlvins::pipeline::runPipeline(seq, options({"faults.imu_clock_jump=restart"}));
  EXPECT_TRUE(r.stopped_by_fault.empty()) << r.stopped_by_fault;
  EXPECT_EQ(count(r, "imu_clock_jump"), 1);
  EXPECT_LT(r.odometry.stamps.back(), jump_at);
  EXPECT_EQ(framesWithFault(r, "imu_clock_jump").size() + framesWithFault(r, "imu_ended").size(), 60u);
}

TEST(DataFaults, ImpossibleImuValuesAreDroppedNotIntegrated) {
  DLVINS_REQUIRE_SHARED();
  const double clean = ate(cleanRun(120));
  for (const double value : {200.0, 1e30}) {
    Fault fault(120, [&](std::vector<ImuSample>& imu, const std::vector<Timestamp>& cam0) {
                  const auto it = std::find_if(imu.begin(), imu.end(), [&](const ImuSample& s) { return s.t_ns >= cam0[60]; });
                  it->acc.x() = value;
                });
    const RunResult r = dlvins::pipeline::runPipeline(faultyClip(fmt::format("spike{}", value), fault), options());
    EXPECT_EQ(count(r, "imu_out_of_range"), 1) << value;
    EXPECT_EQ(r.failures, 0) << value;
    EXPECT_EQ(r.odometry.size(), cleanRun(120).odometry.size()) << value;
    expectPhysical(r);
    // One 5 ms sample left out: the trajectory is the fault-free one within 5 %.
    EXPECT_NEAR(ate(r), clean, 0.05 * clean) << value;
  }
}

TEST(DataFaults, DuplicatedAndReorderedImuSamplesAreDropped) {
  DLVINS_REQUIRE_SHARED();
  Fault fault(120, [](std::vector<ImuSample>& imu, const std::vector<Timestamp>& cam0) {
                std::vector<ImuSample> out;
                for (const auto& s : imu) {
                  out.push_back(s);
                  if (s.t_ns >= cam0[60] && s.t_ns < cam0[61]) out.push_back(s);  // 10 duplicates
                }
                const auto k = static_cast<std::size_t>(
                    std::find_if(out.begin(), out.end(), [&](const ImuSample& s) { return s.t_ns >= cam0[80]; }) - out.begin());
                std::swap(out[k], out[k + 1]);  // two samples in the wrong order
                imu = out;
              });
  const RunResult r = dlvins::pipeline::runPipeline(faultyClip("duplicates", fault), options());
  EXPECT_EQ(count(r, "imu_duplicate"), 10);
  EXPECT_EQ(count(r, "imu_out_of_order"), 1);
  EXPECT_EQ(r.failures, 0);
  EXPECT_EQ(r.odometry.size(), cleanRun(120).odometry.size());
  const double clean = ate(cleanRun(120));
  EXPECT_NEAR(ate(r), clean, 0.05 * clean);
  // Asked to stop at such a sample, the run stops there.
  const RunResult strict =
      dlvins::pipeline::runPipeline(faultyClip("duplicates_strict", fault), options({"faults.imu_out_of_order=stop"}));
  EXPECT_NE(strict.stopped_by_fault.find("imu_duplicate"), std::string::npos) << strict.stopped_by_fault;
}

TEST(DataFaults, AnImuThatEndsEarlyIsReportedAsThatNotAsResets) {
  DLVINS_REQUIRE_SHARED();
  const Timestamp end = cam0Stamps()[50];
  Fault fault(120, [&](std::vector<ImuSample>& imu, const std::vector<Timestamp>&) {
                std::erase_if(imu, [&](const ImuSample& s) { return s.t_ns >= end; });
              });
  const fs::path seq = faultyClip("imu_ended", fault);
  RunResult r = dlvins::pipeline::runPipeline(seq, options());
  EXPECT_EQ(r.failures, 0) << "was: 35 resets";
  EXPECT_EQ(count(r, "imu_ended"), 1);
  EXPECT_NE(r.stopped_by_fault.find("imu_ended"), std::string::npos);
  EXPECT_LT(r.odometry.stamps.back(), end);
  EXPECT_EQ(framesWithFault(r, "imu_ended").size(), 70u);
  // Skip instead: the same poses, no stop.
  const std::size_t poses = r.odometry.size();
  r = dlvins::pipeline::runPipeline(seq, options({"faults.imu_ended=skip"}));
  EXPECT_TRUE(r.stopped_by_fault.empty());
  EXPECT_EQ(r.odometry.size(), poses);
}

TEST(DataFaults, MissingStereoPartnersAreTrackedMonoOrSkippedAndCounted) {
  DLVINS_REQUIRE_SHARED();
  Fault fault(120);
  fault.cam1_missing = 40;
  const fs::path seq = faultyClip("cam1_short", fault);
  RunResult r = dlvins::pipeline::runPipeline(seq, options());
  EXPECT_EQ(count(r, "stereo_partner_missing"), 40) << "was: 40 frames dropped without a word";
  EXPECT_EQ(r.frames_in, 120u);
  EXPECT_EQ(r.failures, 0);
  EXPECT_EQ(r.odometry.size(), cleanRun(120).odometry.size());
  const double clean = ate(cleanRun(120));
  EXPECT_LT(ate(r), 1.5 * clean) << "the last 2 s tracked with cam0 alone";
  EXPECT_EQ(r.source_counters.at("unsynced_frames"), 40.0);
  r = dlvins::pipeline::runPipeline(seq, options({"faults.stereo_partner=skip"}));
  EXPECT_EQ(framesWithFault(r, "stereo_partner_missing").size(), 40u);
  EXPECT_EQ(r.frames_in, 80u) << "the skipped frames are not tracked";
  EXPECT_LT(r.odometry.stamps.back(), cam0Stamps()[80]);
  r = dlvins::pipeline::runPipeline(seq, options({"faults.stereo_partner=stop"}));
  EXPECT_NE(r.stopped_by_fault.find("stereo_partner_missing"), std::string::npos);
}

TEST(DataFaults, ACameraGapIsCountedAndBridgedByTheIntactImu) {
  DLVINS_REQUIRE_SHARED();
  Fault fault(200);
  fault.frames_cut = {60, 90};  // 1.5 s without images, the IMU intact
  const fs::path seq = faultyClip("camera_gap", fault);
  RunResult r = dlvins::pipeline::runPipeline(seq, options());
  EXPECT_EQ(count(r, "camera_gap"), 1);
  ASSERT_EQ(r.faults.size(), 1u);
  EXPECT_EQ(r.faults[0].t_ns, cam0Stamps()[90]);
  EXPECT_EQ(r.failures, 0);
  EXPECT_GT(r.odometry.size(), 130u);
  expectPhysical(r);
  const double clean = ate(cleanRun(200));
  double faulty = ate(r);
  std::printf("1.5 s camera gap: ATE %.4f m (fault-free %.4f m)\n", faulty, clean);
  EXPECT_LT(faulty, 1.5 * clean) << "one IMU interval across the gap";
  // Restart: a new initialization, placed by dead reckoning across the gap: worse, bounded.
  r = dlvins::pipeline::runPipeline(seq, options({"faults.camera_gap=restart"}));
  EXPECT_EQ(r.failures, 0);
  faulty = ate(r);
  std::printf("1.5 s camera gap, restart: ATE %.4f m\n", faulty);
  EXPECT_LT(faulty, 0.1);
  expectPhysical(r);
}

TEST(DataFaults, TheCliExitsFiveOnAStopAndWritesTheFaults) {
  DLVINS_REQUIRE_SHARED();
  const Timestamp end = cam0Stamps()[50];
  const fs::path seq = faultyClip("cli", Fault(120, [&](std::vector<ImuSample>& imu, const std::vector<Timestamp>&) {
                                           std::erase_if(imu, [&](const ImuSample& s) { return s.t_ns >= end; });
                                         }));
  const fs::path out = seq.parent_path() / "out";
  const t::CliRun run = t::runDlvins(fmt::format("run --dataset {} --out {}", seq.string(), out.string()));
  EXPECT_EQ(run.rc, 5) << run.out;
  EXPECT_NE(run.out.find("stopped by a fault in the data"), std::string::npos) << run.out;
  std::ifstream in(out / "summary.json");
  const auto summary = nlohmann::json::parse(in);
  EXPECT_EQ(summary["faults"]["by_kind"]["imu_ended"].get<int>(), 1);
  EXPECT_EQ(summary["faults"]["list"][0]["action"].get<std::string>(), "stopped");
  EXPECT_EQ(summary["failures"].get<int>(), 0);
  EXPECT_TRUE(fs::exists(out / "odometry.tum"));
  // The per-frame CSV: a fault column, a row for every frame after the IMU's end.
  std::ifstream csv(out / "feature_tracker.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_TRUE(header.ends_with(",fault")) << header;
  int rows = 0;
  for (std::string line; std::getline(csv, line);) rows += line.ends_with(",imu_ended");
  EXPECT_EQ(rows, 70);
}

}  // namespace
