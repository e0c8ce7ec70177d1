// dlvins run
#include <memory>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/pipeline/runner.h"

namespace dlvins::app {
namespace {

struct RunArgs {
  std::string dataset;
  std::string out;
  pipeline::RunOptions options;
};

void runRun(const RunArgs& a) {
  const pipeline::RunResult r = pipeline::runPipeline(a.dataset, a.options);
  pipeline::writeRunOutputs(r, a.out);
  fmt::print("{} frames in {:.1f} s ({:.1f} frames/s), {} poses, initialized after {:.2f} s, {} resets; wrote {}\n",
             r.frames_in, r.wall_s, static_cast<double>(r.frames_in) / std::max(1e-9, r.wall_s), r.odometry.size(),
             r.init_time_s, r.failures, a.out);
}

}  // namespace

void registerRun(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand(
      "run", "Run visual-inertial odometry on an EuRoC/ASL sequence and write odometry.tum, feature_tracker.csv and "
             "summary.json (first version: stereo, GFTT + LK).");
  cmd->add_option("--dataset", a->dataset, "EuRoC/ASL folder (holding mav0/)")->required();
  cmd->add_option("--out", a->out, "output folder")->required();
  cmd->add_option("--frontend", a->options.frontend, "front-end: gftt_lk")->capture_default_str();
  cmd->add_option("--mode", a->options.mode, "stereo (mono is not available yet)")->capture_default_str();
  cmd->add_option("--max-features", a->options.tracker.max_features, "keypoint cap")->capture_default_str();
  cmd->add_flag("--sequential", a->options.sequential,
                "run every stage on the caller's thread (default: front-end and estimator on two threads; the "
                "result is the same either way)");
  cmd->callback([a] { runRun(*a); });
}

}  // namespace dlvins::app
