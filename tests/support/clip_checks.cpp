#include "support/clip_checks.h"

#include <cstdio>

#include <gtest/gtest.h>

#include "dlvins/eval/ate.h"
#include "dlvins/io/trajectory_io.h"
#include "support/test_paths.h"

namespace dlvins::testing {

pipeline::RunOptions shippedOptions(const std::string& frontend, const std::string& mode) {
  pipeline::RunOptions o;
  pipeline::composeRunOptions(o, sourceDir() / "configs", "euroc", {}, {"frontend=" + frontend, "mode=" + mode});
  o.extractor.models_dir = (sharedDir() / "models").string();
  o.matcher.models_dir = o.extractor.models_dir;
  o.estimator.max_solver_time_s = 0.0;  // results independent of the machine's load
  return o;
}

double expectClipTracked(pipeline::RunOptions options, double max_ate_m) {
  options.estimator.max_solver_time_s = 0.0;  // results independent of the machine's load
  const pipeline::RunResult r = pipeline::runPipeline(sharedDir() / "data/euroc_MH_01_easy_clip", options);
  EXPECT_EQ(r.frames_in, 400u);
  EXPECT_GE(r.odometry.size(), 300u);
  EXPECT_EQ(r.failures, 0) << (r.reset_reasons.empty() ? "" : r.reset_reasons.front());
  eval::AteOptions ao;
  ao.association.max_diff_s = 0.05;
  const eval::AteResult ate =
      eval::computeAte(io::readTrajectory(sharedDir() / "data/euroc_gt_tum/MH_01_easy.txt"), r.odometry, ao);
  EXPECT_FALSE(ate.failed) << ate.failure_reason;
  EXPECT_LT(ate.stats.rmse, max_ate_m) << options.frontend << " " << options.mode;
  ::testing::Test::RecordProperty("ate_rmse_m", std::to_string(ate.stats.rmse));
  return ate.stats.rmse;
}

double expectShippedClipTracked(const std::string& frontend, const std::string& mode, double max_ate_m) {
  const pipeline::RunOptions o = shippedOptions(frontend, mode);
  EXPECT_EQ(o.frontend, frontend);
  EXPECT_EQ(o.mode, mode);
  const double ate = expectClipTracked(o, max_ate_m);
  std::printf("%s %s: ATE rmse %.4f m\n", frontend.c_str(), mode.c_str(), ate);
  return ate;
}

}  // namespace dlvins::testing
