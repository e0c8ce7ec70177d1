// Loop closure end to end on simulated sequences with exact ground truth: circles that revisit
// the same places (loops found must be true revisits, the loop-closed ATE below the odometry's),
// less than a lap (no loop may be accepted), a false loop forced through verification (the pose
// graph must not let it bend the trajectory), and a loop closer that fails mid-run.
#include <algorithm>
#include <atomic>
#include <fstream>
#include <iostream>

#include <gtest/gtest.h>

#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/dinov2.h"
#include "dlvins/eval/ate.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/loop/place_recognizer.h"
#include "dlvins/loop/visual_loop_closer.h"
#include "dlvins/loop/vlad/vlad_training.h"
#include "dlvins/pipeline/runner.h"
#include "dlvins/sim/sequence_writer.h"
#include "support/seeded_dinov2.h"
#include "support/test_paths.h"

namespace dlvins::pipeline {
namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;

fs::path simulatedLoop(const std::string& name, double seconds, std::uint64_t seed) {
  const fs::path dir = t::makeTempDir(name);
  sim::SimulationOptions so;
  so.motion.preset = "loop";
  so.motion.duration_s = seconds;
  so.seed = seed;
  sim::simulateSequence(dir / "seq", so);
  return dir / "seq";
}

io::Trajectory groundTruth(const fs::path& seq) {
  return io::readTrajectory(seq / "mav0/state_groundtruth_estimate0/data.csv");
}

double ateOf(const io::Trajectory& est, const io::Trajectory& gt) {
  const eval::AteResult ate = eval::computeAte(gt, est);
  EXPECT_FALSE(ate.failed) << ate.failure_reason;
  return ate.stats.rmse;
}

SE3 poseAt(const io::Trajectory& gt, Timestamp t_ns) {
  const auto it = std::lower_bound(gt.stamps.begin(), gt.stamps.end(), t_ns);
  const std::size_t k = it == gt.stamps.end() ? gt.stamps.size() - 1 : static_cast<std::size_t>(it - gt.stamps.begin());
  return gt.poses[k];
}

/// A true loop: its verified edge T_candidate_query agrees with the ground truth's relative pose
/// within 0.3 m and 5 degrees.
bool trueLoop(const io::Trajectory& gt, const loop::LoopRecord& l) {
  const SE3 truth = poseAt(gt, l.t_candidate_ns).inverse() * poseAt(gt, l.t_query_ns);
  return l.verified && (truth.translation() - l.T_candidate_query.translation()).norm() < 0.3 &&
         truth.quaternion().angularDistance(l.T_candidate_query.quaternion()) < 5.0 * M_PI / 180.0;
}

/// Test loop closers: bow with one false loop forced through verification, and one that throws.
std::atomic<int> g_forced{0};
std::atomic<bool> g_injected{false};  ///< the false candidate is next to be verified
std::atomic<Timestamp> g_forced_query{0}, g_forced_candidate{0};  ///< the false loop that was forced
const io::Trajectory* g_truth = nullptr;

/// bow's retrieval, plus once (at the 30th query) the oldest keyframe retrievable as a candidate.
class WithFalseCandidate final : public loop::PlaceRecognizer {
 public:
  explicit WithFalseCandidate(std::unique_ptr<loop::PlaceRecognizer> inner) : inner_(std::move(inner)) {}
  std::vector<Candidate> queryAndAdd(std::uint64_t entry, const Image8U& image, const loop::DescriptorSet& corners,
                                     std::uint64_t before, std::size_t max_results) override {
    auto out = inner_->queryAndAdd(entry, image, corners, before, max_results);
    if (before > 0 && ++queries_ == 30) {
      out.insert(out.begin(), Candidate{before - 1, 0.5});
      g_injected = true;
    }
    return out;
  }

 private:
  std::unique_ptr<loop::PlaceRecognizer> inner_;
  int queries_ = 0;
};

void registerTestClosers() {
  loop::loopCloserRegistry().add(
      "test_false_loop",
      [](const io::Rig& rig, const loop::LoopOptions& o) -> std::unique_ptr<loop::LoopCloser> {
        // A candidate that ground truth says is far away is accepted with the identity as its
        // relative pose (as if the two keyframes were at the same place).
        auto verifier = [](const loop::CandidateView& c, const loop::QueryView& q, const SE3& T_B_C0,
                           const loop::VerificationOptions& v, Timestamp t_candidate, Timestamp t_query) {
          const double apart =
              (poseAt(*g_truth, t_candidate).translation() - poseAt(*g_truth, t_query).translation()).norm();
          if (g_injected.exchange(false) && apart > 2.0) {
            ++g_forced;
            g_forced_query = t_query;
            g_forced_candidate = t_candidate;
            loop::Verdict forced;
            forced.accepted = true;
            forced.reason = "accepted";
            forced.matches = forced.inliers_f = forced.inliers_pnp = 99;
            return forced;
          }
          return loop::verifyLoop(c, q, T_B_C0, v);
        };
        return std::make_unique<loop::VisualLoopCloser>(
            "test_false_loop", rig, o, std::make_unique<WithFalseCandidate>(loop::makeBowRecognizer(o)), verifier);
      },
      "test only: bow with one false loop forced through verification");
  loop::loopCloserRegistry().add(
      "test_throwing",
      [](const io::Rig& rig, const loop::LoopOptions& o) -> std::unique_ptr<loop::LoopCloser> {
        auto verifier = [](const loop::CandidateView&, const loop::QueryView&, const SE3&,
                           const loop::VerificationOptions&, Timestamp, Timestamp) -> loop::Verdict {
          throw std::runtime_error("verification exploded");
        };
        return std::make_unique<loop::VisualLoopCloser>("test_throwing", rig, o, loop::makeBowRecognizer(o), verifier);
      },
      "test only: bow whose verification throws");
}

TEST(LoopClosure, BowFindsOnlyTrueRevisitsOnTwoLapsAndLowersTheAte) {
  registerTestClosers();
  const fs::path seq = simulatedLoop("loop_two_laps", 46.0, 21);
  const io::Trajectory gt = groundTruth(seq);
  RunOptions o;
  o.sequential = true;
  o.loop.name = "bow";
  // 80 tracks instead of 256: an odometry that drifts (23 mm over 40 m here, 11 mm with 256), so
  // that correcting the drift shows.
  o.tracker.max_features = 80;
  const RunResult r = runPipeline(seq, o);
  ASSERT_EQ(r.loop_closed.size(), r.odometry.size());
  ASSERT_TRUE(r.loop.stopped.empty()) << r.loop.stopped;
  const double ate_odom = ateOf(r.odometry, gt), ate_loop = ateOf(r.loop_closed, gt);
  int accepted = 0;
  for (const auto& l : r.loop.records) {
    if (!l.accepted) continue;
    ++accepted;
    EXPECT_TRUE(trueLoop(gt, l)) << "false loop " << l.t_query_ns << " -> " << l.t_candidate_ns;
  }
  EXPECT_GE(accepted, 3) << "the second lap revisits the first";
  EXPECT_EQ(static_cast<std::size_t>(accepted), r.loop.accepted);
  EXPECT_LT(ate_loop, 0.85 * ate_odom) << "loop-closed " << ate_loop << " m, odometry " << ate_odom << " m";
  // The final graph's path: every odometry pose, corrected at least as well as online.
  ASSERT_EQ(r.loop_final.size(), r.odometry.size());
  const double ate_final = ateOf(r.loop_final, gt);
  EXPECT_LT(ate_final, 0.85 * ate_odom) << "final graph " << ate_final << " m, odometry " << ate_odom << " m";
  EXPECT_LT(ate_final, 1.05 * ate_loop) << "final graph " << ate_final << " m, online " << ate_loop << " m";
  // Every verified loop carries the sigmas it has in the graph.
  for (const auto& l : r.loop.records)
    if (l.verified) {
      EXPECT_GT(l.sigma_t_m, 0.0);
      EXPECT_GT(l.sigma_yaw_rad, 0.0);
    }
  std::cout << "two laps, stereo bow, 80 tracks: ATE odometry " << ate_odom << " m, loop-closed " << ate_loop
            << " m (final graph " << ate_final << " m), "
            << accepted << " loops of " << r.loop.records.size() << " candidates, " << r.loop.keyframes
            << " database keyframes\n";
  // Outputs: loops.csv with its header, loop counters in summary.json.
  const fs::path out = t::makeTempDir("loop_two_laps_out");
  writeRunOutputs(r, out);
  std::ifstream csv(out / "loops.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("t_query_ns,t_candidate_ns,similarity,matches,inliers_f,inliers_pnp,accepted,reason,", 0), 0u)
      << header;
  EXPECT_TRUE(fs::exists(out / "loop.tum"));
  EXPECT_TRUE(fs::exists(out / "loop_final.tum"));
  EXPECT_NE(header.find(",qz,sigma_t_m,sigma_yaw_rad"), std::string::npos) << header;

  // One false loop forced through verification: the pose graph switches it off.
  g_truth = &gt;
  g_forced = 0;
  o.loop.name = "test_false_loop";
  const RunResult f = runPipeline(seq, o);
  EXPECT_EQ(g_forced.load(), 1);
  int forced_rows = 0;
  for (const auto& l : f.loop.records)
    if (l.t_query_ns == g_forced_query.load() && l.t_candidate_ns == g_forced_candidate.load()) {
      ++forced_rows;
      EXPECT_FALSE(l.accepted) << "the forced false loop was kept";
      EXPECT_TRUE(l.reason == "odometry_gate" || l.reason == "inconsistent") << l.reason;
    }
  EXPECT_EQ(forced_rows, 1);
  const double ate_false = ateOf(f.loop_closed, gt);
  EXPECT_LT(ate_false, 1.05 * ate_loop + 0.002) << "with the false loop " << ate_false << " m";
}

TEST(LoopClosure, NoLoopIsAcceptedBeforeTheFirstRevisitAndAFailingCloserLeavesTheOdometry) {
  registerTestClosers();
  // 18 s: at rest, then three quarters of a lap; nothing is seen twice.
  const fs::path seq = simulatedLoop("loop_no_revisit", 18.0, 22);
  const io::Trajectory gt = groundTruth(seq);
  RunOptions o;
  o.sequential = true;
  o.loop.name = "bow";
  // The default exclusion of the 50 newest keyframes (about 5 m here). With 20 (1.5 m) it accepts a
  // few loops between overlapping views, each edge within 13 mm of the truth: true, but no revisit.
  const RunResult r = runPipeline(seq, o);
  EXPECT_GT(r.loop.queries, 10u);
  EXPECT_EQ(r.loop.accepted, 0u);
  for (const auto& l : r.loop.records) EXPECT_FALSE(l.accepted) << l.t_query_ns << " -> " << l.t_candidate_ns;
  // The odometry is untouched, and loop.tum equals it (no correction).
  RunOptions none = o;
  none.loop.name = "none";
  const RunResult odometry_only = runPipeline(seq, none);
  ASSERT_EQ(r.odometry.size(), odometry_only.odometry.size());
  ASSERT_EQ(r.loop_closed.size(), r.odometry.size());
  for (std::size_t k = 0; k < r.odometry.size(); ++k) {
    EXPECT_EQ(r.odometry.poses[k].translation(), odometry_only.odometry.poses[k].translation()) << k;
    EXPECT_EQ(r.loop_closed.poses[k].translation(), r.odometry.poses[k].translation()) << "no correction " << k;
  }
  // Without loops the final graph is the odometry too (identity corrections, to rounding).
  ASSERT_EQ(r.loop_final.size(), r.odometry.size());
  for (std::size_t k = 0; k < r.odometry.size(); ++k)
    EXPECT_LT((r.loop_final.poses[k].translation() - r.odometry.poses[k].translation()).norm(), 1e-9) << k;
  // A loop closer whose verification throws stops with the reason; the odometry carries on, whole.
  o.loop.name = "test_throwing";
  o.loop.exclude_recent = 1;
  const RunResult thrown = runPipeline(seq, o);
  EXPECT_NE(thrown.loop.stopped.find("verification exploded"), std::string::npos) << thrown.loop.stopped;
  EXPECT_EQ(thrown.odometry.size(), odometry_only.odometry.size());
  EXPECT_NEAR(ateOf(thrown.odometry, gt), ateOf(odometry_only.odometry, gt), 1e-12);
}

TEST(LoopClosure, AMissingOrCorruptVocabularyIsAnErrorAtStartUpNamingTheFile) {
  const fs::path seq = simulatedLoop("loop_bad_vocabulary", 3.0, 23);
  const fs::path dir = t::makeTempDir("bad_vocabulary");
  RunOptions o;
  o.sequential = true;
  o.loop.name = "bow";
  o.loop.vocabulary = (dir / "missing.dlvbow").string();
  try {
    runPipeline(seq, o);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.dlvbow"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "corrupt.dlvbow") << "not a vocabulary";
  o.loop.vocabulary = (dir / "corrupt.dlvbow").string();
  try {
    runPipeline(seq, o);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt.dlvbow"), std::string::npos) << e.what();
  }
}

/// A small DINOv2 in the official layout (width 64, 3 blocks, 1 head), seeded random weights: the
/// official ViT-S/14 weights cannot be had offline.
fs::path smallDinov2(const fs::path& dir) {
  dnn::Dinov2Config c;
  c.width = 64;
  c.depth = 3;
  c.heads = 1;
  c.mlp_hidden = 256;
  const dnn::StateDict d = t::seededDinov2(c, 3);
  const fs::path file = dir / "small_dinov2.pth";
  dnn::saveCheckpoint(d, file);
  return file;
}

TEST(LoopClosure, AnylocRunsEndToEndWithFittedCentresAndChecksItsFilesAtStartUp) {
  const fs::path seq = simulatedLoop("loop_anyloc", 12.0, 24);
  const io::Trajectory gt = groundTruth(seq);
  const fs::path dir = t::makeTempDir("anyloc_files");
  RunOptions o;
  o.sequential = true;
  o.loop.name = "anyloc";
  o.loop.dinov2 = smallDinov2(dir).string();
  o.loop.anyloc.layer = 2;
  // VLAD centres fitted on the sequence's own images (every 10th), as `dlvins vocab train --vlad` does.
  std::vector<fs::path> images;
  for (const auto& e : fs::directory_iterator(seq / "mav0/cam0/data")) images.push_back(e.path());
  std::sort(images.begin(), images.end());
  std::vector<fs::path> every10;
  for (std::size_t i = 0; i < images.size(); i += 10) every10.push_back(images[i]);
  auto net = dnn::Dinov2::load(o.loop.dinov2, o.loop.anyloc);
  loop::VladTrainOptions vt;
  const loop::VladVocabulary centres = loop::trainVladVocabulary(*net, every10, vt);
  EXPECT_EQ(centres.k(), 32);
  EXPECT_EQ(centres.dim(), 64);
  o.loop.vlad = (dir / "centres.vlad").string();
  centres.save(o.loop.vlad);
  o.loop.exclude_recent = 10;
  o.loop.tau_sim = 0.0;
  const RunResult r = runPipeline(seq, o);
  EXPECT_TRUE(r.loop.stopped.empty()) << r.loop.stopped;
  EXPECT_GT(r.loop.queries, 5u);
  EXPECT_GT(r.loop.records.size(), 5u) << "tau_sim 0: every query has candidates";
  for (const auto& l : r.loop.records) {
    if (l.accepted) {
      EXPECT_TRUE(trueLoop(gt, l)) << "false loop " << l.t_query_ns << " -> " << l.t_candidate_ns;
    }
  }
  EXPECT_EQ(r.loop.timing.at("loop_retrieval").count, r.loop.keyframes);
  // Files checked before the run: centres of another dimension (AnyLoc's ViT-G/14, 1536-d), a
  // missing checkpoint.
  const fs::path vitg = t::sharedDir() / "models/anyloc_vlad/libtorch_plain/dinov2_vitg14_l31_value_c32_urban_c_centers.plain.pt";
  if (!t::sharedDir().empty() && fs::exists(vitg)) {
    RunOptions wrong = o;
    wrong.loop.vlad = vitg.string();
    try {
      runPipeline(seq, wrong);
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("c_centers"), std::string::npos) << e.what();
    }
  }
  RunOptions missing = o;
  missing.loop.dinov2 = (dir / "nothing.pth").string();
  EXPECT_THROW(runPipeline(seq, missing), InputError);
}

TEST(LoopClosure, AMatchingFrontEndVerifiesLoopsWithItsOwnDescriptors) {
  DLVINS_REQUIRE_SHARED();  // XFeat's weights
  const fs::path seq = simulatedLoop("loop_xfeat_nn", 12.0, 25);
  const io::Trajectory gt = groundTruth(seq);
  RunOptions o;
  // Composed as `dlvins run --frontend xfeat_nn` composes it (configs/trackers/nn.yaml, ...).
  composeRunOptions(o, t::sourceDir() / "configs", "euroc", {}, {"frontend=xfeat_nn"});
  o.sequential = true;
  o.loop.name = "bow";
  o.loop.exclude_recent = 3;  // loops between keyframes a few tenths of a metre apart: overlapping views
  const RunResult r = runPipeline(seq, o);
  ASSERT_TRUE(r.loop.stopped.empty()) << r.loop.stopped;
  EXPECT_GT(r.loop.keyframes, 20u);
  EXPECT_EQ(r.loop.learned_descriptors, r.loop.keyframes) << "XFeat's descriptors, not BRIEF";
  EXPECT_EQ(r.loop.brief_descriptors, 0u);
  EXPECT_GE(r.loop.accepted, 3u);
  for (const auto& l : r.loop.records) {
    if (l.accepted) {
      EXPECT_TRUE(trueLoop(gt, l)) << "false loop " << l.t_query_ns << " -> " << l.t_candidate_ns;
    }
  }
}

}  // namespace
}  // namespace dlvins::pipeline
