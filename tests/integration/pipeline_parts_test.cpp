// The pipeline's seams: a source, a tracker and a verifier written only here plug in by name and
// run end to end; the stage group's one error path; the IMU frame applied through the Rig.
#include <atomic>
#include <set>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/eval/ate.h"
#include "dlvins/frontend/track/lk_tracker.h"
#include "dlvins/frontend/verify/fm_ransac.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/pipeline/runner.h"
#include "dlvins/pipeline/stages.h"
#include "dlvins/sim/sequence_writer.h"
#include "support/test_paths.h"

namespace dlvins::pipeline {
namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;

std::atomic<int> g_memory_frames{0}, g_tracked{0}, g_verified{0};

/// A source that hands out images from memory (decoded up front), as a bag reader would, and
/// that can fail at a given frame.
class MemorySource final : public io::SensorSource {
 public:
  /// `ignore_imu_pose`: read the IMU as if it were the body frame (what dlvins did before the Rig).
  MemorySource(const fs::path& dataset, const io::SourceOptions& options, int fail_at = -1,
               bool ignore_imu_pose = false)
      : reader_(dataset, options), fail_at_(fail_at) {
    ImuCalibration imu = reader_.imu();
    if (ignore_imu_pose) imu.T_B_I = SE3();
    rig_ = io::Rig::fromBodyFrame(reader_.cameras(), imu);
  }
  std::string name() const override { return "test_memory"; }
  const io::Rig& rig() const override { return rig_; }
  std::optional<io::Measurement> next() override {
    auto m = reader_.next();
    if (!m) return m;
    if (auto* frame = std::get_if<ImageFrame>(&*m)) {
      if (static_cast<int>(frame->seq) == fail_at_)
        throw InputError("the test source fails here", {"memory", static_cast<int>(frame->seq), "frame"});
      for (auto& image : frame->images) image = LazyImage(Image8U(image.get()));
      ++g_memory_frames;
    }
    return m;
  }

 private:
  io::EurocReader reader_;
  io::Rig rig_;
  int fail_at_;
};

/// A tracker that delegates to LK and counts its frames.
class CountingTracker final : public frontend::Tracker {
 public:
  explicit CountingTracker(frontend::TrackerParts p)
      : lk_(std::move(p.cameras), std::move(p.extractor), std::move(p.verifier), p.options.tracker, p.options.lk) {}
  std::string name() const override { return "testcount"; }
  frontend::FeatureFrame track(Timestamp t_ns, std::uint64_t seq, const std::vector<const Image8U*>& images) override {
    ++g_tracked;
    return lk_.track(t_ns, seq, images);
  }

 private:
  frontend::LkTracker lk_;
};

/// A verifier that delegates to fm_ransac and counts its calls.
class CountingVerifier final : public frontend::Verifier {
 public:
  explicit CountingVerifier(const frontend::VerifierOptions& o) : ransac_(o) {}
  std::string name() const override { return "test_counting"; }
  std::vector<bool> inliers(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) override {
    ++g_verified;
    return ransac_.inliers(a, b);
  }

 private:
  frontend::FmRansacVerifier ransac_;
};

/// A loop closer that records what it gets and, after five marginalized keyframes, reports a
/// fixed drift correction.
struct ShiftLoopCloser final : public loop::LoopCloser {
  static inline const SE3 kDrift{Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())),
                                 Eigen::Vector3d(1.0, -2.0, 0.5)};
  static inline std::vector<loop::Keyframe> seen;
  static inline std::size_t marginalized = 0;
  std::string name() const override { return "test_shift"; }
  void add(const loop::Keyframe& k) override {
    seen.push_back(k);
    if (k.event.kind == estimator::KeyframeEvent::Kind::Marginalized) ++marginalized;
  }
  std::optional<SE3> drift() const override { return marginalized >= 5 ? std::optional<SE3>(kDrift) : std::nullopt; }
};

void registerTestParts() {
  loop::loopCloserRegistry().add(
      "test_shift", [](const io::Rig&, const loop::LoopOptions&) { return std::make_unique<ShiftLoopCloser>(); },
      "test only: a fixed drift correction after five keyframes");
  io::sourceRegistry().add(
      "test_memory",
      {[](const fs::path& p, const io::SourceOptions& o) { return std::make_unique<MemorySource>(p, o); },
       [](const fs::path&) { return false; }},
      "test only: EuRoC folder served from memory");
  frontend::trackerRegistry().add(
      "testcount", [](frontend::TrackerParts p) { return std::make_unique<CountingTracker>(std::move(p)); },
      "test only: LK, counted");
  frontend::verifierRegistry().add(
      "test_counting", [](const frontend::VerifierOptions& o) { return std::make_unique<CountingVerifier>(o); },
      "test only: fm_ransac, counted");
}

fs::path simulated(const std::string& name, double seconds, const SE3& T_B_I = SE3()) {
  const fs::path dir = t::makeTempDir(name);
  sim::SimulationOptions so;
  so.motion.preset = "handheld";
  so.motion.duration_s = seconds;
  so.seed = 5;
  so.T_B_I = T_B_I;
  sim::simulateSequence(dir / "seq", so);
  return dir / "seq";
}

double ateOf(const io::Trajectory& est, const fs::path& seq) {
  const eval::AteResult ate =
      eval::computeAte(io::readTrajectory(seq / "mav0/state_groundtruth_estimate0/data.csv"), est);
  EXPECT_FALSE(ate.failed) << ate.failure_reason;
  return ate.stats.rmse;
}

TEST(PipelineParts, PartsWrittenInTheTestPlugInByNameAndRunEndToEnd) {
  registerTestParts();
  EXPECT_NE(describeParts().find("test_memory"), std::string::npos);
  EXPECT_NE(describeParts().find("testcount"), std::string::npos);
  const fs::path seq = simulated("parts", 10.0);
  RunOptions builtin;
  builtin.sequential = true;
  const RunResult a = runPipeline(seq, builtin);

  RunOptions plugged = builtin;
  plugged.source = "test_memory";
  plugged.frontend = "gftt_testcount";
  plugged.verifier.name = "test_counting";
  g_memory_frames = g_tracked = g_verified = 0;
  const RunResult b = runPipeline(seq, plugged);
  EXPECT_EQ(g_memory_frames.load(), static_cast<int>(b.frames_in));
  EXPECT_EQ(g_tracked.load(), static_cast<int>(b.frames_in));
  EXPECT_GE(g_verified.load(), static_cast<int>(b.frames_in) - 1);  // every frame after the first
  // The same computation behind the seams: the same trajectory, bit for bit.
  ASSERT_EQ(a.odometry.size(), b.odometry.size());
  ASSERT_GT(a.odometry.size(), 150u);
  for (std::size_t k = 0; k < a.odometry.size(); ++k) {
    EXPECT_EQ(a.odometry.stamps[k], b.odometry.stamps[k]);
    EXPECT_EQ(a.odometry.poses[k].translation(), b.odometry.poses[k].translation()) << k;
  }
  const double ate = ateOf(b.odometry, seq);
  EXPECT_LT(ate, 0.02) << "10 s hand-held, stereo";
  // Threaded, the same parts, the same result (no solver time cap).
  plugged.sequential = false;
  plugged.estimator.max_solver_time_s = 0.0;
  const RunResult c = runPipeline(seq, plugged);
  ASSERT_EQ(c.odometry.size(), a.odometry.size());
  for (std::size_t k = 0; k < a.odometry.size(); ++k)
    EXPECT_EQ(a.odometry.poses[k].translation(), c.odometry.poses[k].translation()) << k;
  // Unknown names are errors naming what is known.
  RunOptions unknown = builtin;
  unknown.source = "rosbag9";
  EXPECT_THROW(runPipeline(seq, unknown), InputError);
  unknown = builtin;
  unknown.verifier.name = "magic";
  EXPECT_THROW(runPipeline(seq, unknown), InputError);
  unknown = builtin;
  unknown.frontend = "gftt_nothing";
  EXPECT_THROW(runPipeline(seq, unknown), InputError);
}

TEST(PipelineParts, ALoopCloserGetsTheKeyframesWithImagesAndItsCorrectionComesBack) {
  registerTestParts();
  const fs::path seq = simulated("parts_loop", 8.0);
  RunOptions o;
  o.sequential = true;
  const RunResult odometry_only = runPipeline(seq, o);
  EXPECT_TRUE(odometry_only.loop_closed.empty());
  o.loop.name = "test_shift";
  ShiftLoopCloser::seen.clear();
  ShiftLoopCloser::marginalized = 0;
  const RunResult r = runPipeline(seq, o);
  // The odometry is untouched by the loop closer.
  ASSERT_EQ(r.odometry.size(), odometry_only.odometry.size());
  for (std::size_t k = 0; k < r.odometry.size(); ++k)
    EXPECT_EQ(r.odometry.poses[k].translation(), odometry_only.odometry.poses[k].translation()) << k;
  // Keyframes in order, each entered before it leaves, with its images.
  ASSERT_GT(ShiftLoopCloser::seen.size(), 20u);
  EXPECT_EQ(r.loop_keyframes, ShiftLoopCloser::seen.size());
  std::set<std::uint64_t> alive;
  for (const auto& k : ShiftLoopCloser::seen) {
    if (k.event.kind == estimator::KeyframeEvent::Kind::Entered) {
      EXPECT_TRUE(alive.insert(k.event.frame_id).second);
    } else {
      EXPECT_EQ(alive.erase(k.event.frame_id), 1u);
    }
    ASSERT_EQ(k.images.size(), 2u) << "seq " << k.event.seq;
    EXPECT_EQ(k.images[0].get().width, 752);
    EXPECT_FALSE(k.event.landmarks.empty() && k.event.kind == estimator::KeyframeEvent::Kind::Marginalized);
  }
  // Before the correction the loop-closed trajectory is the odometry; after it, T_W_odom * odometry.
  ASSERT_EQ(r.loop_closed.size(), r.odometry.size());
  std::size_t corrected = 0;
  for (std::size_t k = 0; k < r.odometry.size(); ++k) {
    const SE3& odom = r.odometry.poses[k];
    const SE3& closed = r.loop_closed.poses[k];
    const bool shifted = (closed.translation() - odom.translation()).norm() > 0.1;
    const SE3 expected = shifted ? ShiftLoopCloser::kDrift * odom : odom;
    EXPECT_LT((closed.translation() - expected.translation()).norm(), 1e-9) << k;
    EXPECT_LT(closed.quaternion().angularDistance(expected.quaternion()), 1e-9) << k;
    if (shifted)
      ++corrected;
    else
      EXPECT_EQ(corrected, 0u) << "once corrected, stays corrected";
  }
  EXPECT_GT(corrected, r.odometry.size() / 2);
  // Threaded: the loop closer runs on its own thread; the run completes with both trajectories.
  o.sequential = false;
  ShiftLoopCloser::seen.clear();
  ShiftLoopCloser::marginalized = 0;
  const RunResult threaded = runPipeline(seq, o);
  EXPECT_EQ(threaded.loop_closed.size(), threaded.odometry.size());
  EXPECT_EQ(threaded.loop_keyframes, ShiftLoopCloser::seen.size());
  const fs::path out = t::makeTempDir("parts_loop_out");
  writeRunOutputs(threaded, out);
  EXPECT_TRUE(fs::exists(out / "loop.tum"));
}

TEST(PipelineParts, AnErrorInAnyStageEndsEveryScheduleWithThatError) {
  const fs::path seq = simulated("parts_error", 4.0);
  for (const bool sequential : {true, false}) {
    RunOptions o;
    o.sequential = sequential;
    MemorySource failing(seq, o.reader, 30);
    try {
      runPipeline(failing, o);
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().line, 30) << e.what();
    }
  }
  // A consumer's error stops the stages before they finish their input.
  std::atomic<int> produced{0};  // before the group: its stage counts here
  StageGroup group(Schedule::Threaded);
  Pull<int> numbers = [&produced]() -> std::optional<int> {
    return produced < 100000 ? std::optional<int>(produced++) : std::nullopt;
  };
  const Pull<int> doubled = group.stage<int, int>(
      "double", numbers, [](int& v, const Emit<int>& emit) { emit(2 * v); }, 4);
  EXPECT_THROW(drain<int>(group, doubled,
                          [](int& v) {
                            if (v == 20) throw std::runtime_error("consumer");
                          }),
               std::runtime_error);
  EXPECT_LT(produced.load(), 1000);
}

TEST(PipelineParts, AnImuFrameThatIsNotTheBodyFrameGivesTheSameAccuracy) {
  // The IMU 20 cm away and turned (Kalibr-style calibration with a body frame of its own): the
  // cameras and the ground truth stay in the body frame, the IMU samples are in the IMU frame.
  const SE3 T_B_I(Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, -2, 3).normalized())),
                  Eigen::Vector3d(0.1, -0.05, 0.2));
  const fs::path body = simulated("imu_body", 10.0);
  const fs::path moved = simulated("imu_moved", 10.0, T_B_I);
  RunOptions o;
  o.sequential = true;
  const RunResult a = runPipeline(body, o);
  const RunResult b = runPipeline(moved, o);
  EXPECT_EQ(a.failures, 0);
  EXPECT_EQ(b.failures, 0);
  const double ate_body = ateOf(a.odometry, body), ate_moved = ateOf(b.odometry, moved);
  ::testing::Test::RecordProperty("ate_body_m", std::to_string(ate_body));
  ::testing::Test::RecordProperty("ate_moved_m", std::to_string(ate_moved));
  EXPECT_LT(ate_moved, 1.5 * ate_body + 0.002) << "body " << ate_body << " moved " << ate_moved;
  // The camera extrinsics come back in the data's body frame.
  const io::EurocReader reader(moved);
  EXPECT_LT((b.extrinsics[0].translation() - reader.cameras()[0].T_B_C.translation()).norm(), 1e-9);
  // Ignoring T_B_I (what dlvins did before) is far worse on the same data.
  MemorySource ignoring(moved, o.reader, -1, /*ignore_imu_pose=*/true);
  const RunResult c = runPipeline(ignoring, o);
  const double ate_ignored = c.odometry.size() > 10 ? ateOf(c.odometry, moved) : 1e9;
  ::testing::Test::RecordProperty("ate_ignoring_T_B_I_m", std::to_string(ate_ignored));
  EXPECT_GT(ate_ignored, 3.0 * ate_moved) << "ignored " << ate_ignored << " applied " << ate_moved;
}

}  // namespace
}  // namespace dlvins::pipeline
