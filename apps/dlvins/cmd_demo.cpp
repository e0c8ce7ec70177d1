// dlvins demo: the built-in default job, end to end on the simulator: simulate the default
// sequence, run stereo VIO on it, evaluate against the exact ground truth, and plot.
#include <memory>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/eval/rpe.h"
#include "dlvins/pipeline/runner.h"
#include "dlvins/sim/sequence_writer.h"

namespace dlvins::app {
namespace {

struct DemoArgs {
  std::string out = "build/demo";
  double duration_s = 20.0;
  bool plot = true;
};

void runDemo(const DemoArgs& a) {
  const std::filesystem::path out = a.out;
  // 1. Simulate the default sequence (EuRoC layout, exact ground truth).
  sim::SimulationOptions so;
  so.motion.preset = "handheld";
  so.motion.duration_s = a.duration_s;
  const auto seq = out / "sequence";
  fmt::print("[1/4] simulating {} s of stereo + IMU (preset handheld, world room) into {}\n", a.duration_s,
             seq.string());
  const sim::SimulationReport sr = sim::simulateSequence(seq, so);
  fmt::print("      {} stereo frames, {} IMU samples, path {:.1f} m, rendered in {:.1f} s\n", sr.frames,
             sr.imu_samples, sr.path_length_m, sr.render_wall_s);

  // 2. Run the estimator on it, exactly as `dlvins run` does.
  fmt::print("[2/4] running stereo VIO (gftt_lk) on it\n");
  const pipeline::RunOptions options;  // the built-in defaults
  const pipeline::RunResult run = pipeline::runPipeline(seq, options);
  pipeline::writeRunOutputs(run, out / "run");
  fmt::print("      {} frames in {:.1f} s ({:.1f} frames/s), {} poses, {} resets\n", run.frames_in, run.wall_s,
             static_cast<double>(run.frames_in) / std::max(1e-9, run.wall_s), run.odometry.size(), run.failures);

  // 3. Evaluate against the simulator's ground truth.
  fmt::print("[3/4] evaluating against the exact ground truth\n");
  const io::Trajectory gt = io::readTrajectory(seq / "mav0/state_groundtruth_estimate0/data.csv");
  const io::Trajectory est = io::readTrajectory(out / "run/odometry.tum");
  nlohmann::json summary;
  for (const auto mode : {eval::AlignMode::SE3, eval::AlignMode::PosYaw, eval::AlignMode::Sim3}) {
    eval::AteOptions o;
    o.align = mode;
    const eval::AteResult r = eval::computeAte(gt, est, o);
    fmt::print("      ATE ({:6}) rmse {:.4f} m ({:.2f} % of {:.1f} m)  max {:.4f} m  pairs {}  scale {:.4f}  {}\n",
               eval::alignModeName(mode), r.stats.rmse, 100.0 * r.stats.rmse / std::max(1e-9, r.gt_length_m),
               r.gt_length_m, r.stats.max, r.pairs, r.scale, r.failed ? "FAILED" : "ok");
    summary[std::string(eval::alignModeName(mode))] = ateJson(r, o);
  }
  eval::RpeOptions ro;
  ro.delta = 1.0;
  ro.unit = eval::DeltaUnit::Seconds;
  const eval::RpeResult rpe = eval::computeRpe(gt, est, ro);
  fmt::print("      RPE (1 s)  trans rmse {:.4f} m  rot rmse {:.4f} deg  pairs {}\n", rpe.translation.rmse,
             rpe.rotation.rmse, rpe.id_pairs.size());
  writeJson(summary, out / "ate.json");

  // 4. Plot.
  if (a.plot) {
    eval::AteOptions o;
    runPlotScript(plotDescription(gt, {est}, {"dlvins gftt_lk stereo"}, o, "dlvins demo: simulated handheld sequence"),
                  out / "trajectory.png");
    fmt::print("[4/4] wrote {}\n", (out / "trajectory.png").string());
  }
  fmt::print("outputs: {}/run/{{odometry.tum,summary.json,feature_tracker.csv}}, {}/ate.json\n", out.string(),
             out.string());
}

}  // namespace

void registerDemo(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "Run the built-in default job end to end: simulate the default sequence (handheld preset, stereo + IMU), run "
      "stereo VIO on it, evaluate against the exact ground truth and plot");
  cmd->add_option("--out", args->out, "output folder")->capture_default_str();
  cmd->add_option("--duration", args->duration_s, "length of the simulated sequence [s]")->capture_default_str();
  cmd->add_flag("!--no-plot", args->plot, "skip the plot (no matplotlib needed)");
  cmd->callback([args] { runDemo(*args); });
}

}  // namespace dlvins::app
