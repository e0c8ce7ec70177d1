// The learned LK front-ends end to end on the real EuRoC clip (MH_01_easy, 400 stereo frames at
// 752x480), composed as `dlvins run --frontend NAME [--set mode=mono]` composes them: no estimator
// reset, most frames with a pose, and an ATE (SE(3)-aligned, 50 ms association) that a working VIO
// reaches easily here (the GFTT front-end reaches ~0.005 m stereo / ~0.01 m mono, VINS-Fusion 0.006 m).

#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "dlvins/eval/ate.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/pipeline/runner.h"
#include "support/test_paths.h"

namespace dlvins::pipeline {
namespace {

namespace t = dlvins::testing;

RunOptions shippedOptions(const std::string& frontend, const std::string& mode) {
  RunOptions o;
  composeRunOptions(o, t::sourceDir() / "configs", "euroc", {}, {"frontend=" + frontend, "mode=" + mode});
  o.extractor.models_dir = (t::sharedDir() / "models").string();
  return o;
}

void runClip(const std::string& frontend, const std::string& mode) {
  DLVINS_REQUIRE_SHARED();
  const RunOptions o = shippedOptions(frontend, mode);
  ASSERT_EQ(o.frontend, frontend);
  ASSERT_EQ(o.mode, mode);
  const RunResult r = runPipeline(t::sharedDir() / "data/euroc_MH_01_easy_clip", o);
  EXPECT_EQ(r.frames_in, 400u);
  EXPECT_GE(r.odometry.size(), 300u);
  EXPECT_EQ(r.failures, 0) << (r.reset_reasons.empty() ? "" : r.reset_reasons.front());
  eval::AteOptions ao;
  ao.association.max_diff_s = 0.05;
  const eval::AteResult ate =
      eval::computeAte(io::readTrajectory(t::sharedDir() / "data/euroc_gt_tum/MH_01_easy.txt"), r.odometry, ao);
  EXPECT_FALSE(ate.failed) << ate.failure_reason;
  EXPECT_LT(ate.stats.rmse, 0.03);
  std::printf("%s %s: %zu poses, %d resets, ATE rmse %.4f m\n", frontend.c_str(), mode.c_str(), r.odometry.size(),
              r.failures, ate.stats.rmse);
  ::testing::Test::RecordProperty("ate_rmse_m", std::to_string(ate.stats.rmse));
}

TEST(LearnedVio, AlikedLkStereo) { runClip("aliked_lk", "stereo"); }
TEST(LearnedVio, AlikedLkMono) { runClip("aliked_lk", "mono"); }
TEST(LearnedVio, XfeatLkMono) { runClip("xfeat_lk", "mono"); }

}  // namespace
}  // namespace dlvins::pipeline
