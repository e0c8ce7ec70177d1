// dlvins demo: the built-in default job. It simulates the default sequence and, until the
// estimator lands, evaluates an example estimate with known errors against its ground truth.
#include <memory>
#include <numbers>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/core/so3.h"
#include "dlvins/eval/rpe.h"
#include "dlvins/eval/synthetic_trajectory.h"
#include "dlvins/io/euroc/euroc_reader.h"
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
  fmt::print("simulating {} s of stereo + IMU (preset handheld, world room) into {}\n", a.duration_s, seq.string());
  const sim::SimulationReport sr = sim::simulateSequence(seq, so);
  fmt::print("  {} stereo frames, {} IMU samples, path {:.1f} m, rendered in {:.1f} s\n", sr.frames, sr.imu_samples,
             sr.path_length_m, sr.render_wall_s);
  io::EurocReader reader(seq);
  const io::Trajectory gt = *reader.groundTruth();
  fmt::print("  read back: {} frames, {} cameras, {} ground-truth poses\n", reader.frameCount(),
             reader.cameras().size(), gt.size());
  // 2. Until the estimator lands, evaluate an example estimate with known errors against it.
  fmt::print("evaluating an example estimate (drift + noise, known by construction) against the ground truth\n");
  eval::EstimatePerturbation p;
  p.frame.R = so3::exp(Eigen::Vector3d(0.0, 0.0, 0.6));
  p.frame.t = Eigen::Vector3d(2.0, -1.0, 0.5);
  p.frame.scale = 1.0;
  const io::Trajectory est = eval::perturbEstimate(gt, p);
  const auto gt_path = out / "ground_truth.csv";

  const auto est_path = out / "estimate.tum";
  io::writeTrajectory(gt, gt_path, io::TrajectoryFormat::Asl);
  io::writeTrajectory(est, est_path, io::TrajectoryFormat::Tum);
  fmt::print("example: {} ({} poses, ASL) and {} ({} poses, TUM)\n", gt_path.string(), gt.size(), est_path.string(),
             est.size());

  // Read back what was written, exactly as a user's files would be.
  const io::Trajectory gt_file = io::readTrajectory(gt_path);
  const io::Trajectory est_file = io::readTrajectory(est_path);
  nlohmann::json summary;
  for (const auto mode : {eval::AlignMode::SE3, eval::AlignMode::Sim3, eval::AlignMode::PosYaw}) {
    eval::AteOptions o;
    o.align = mode;
    const eval::AteResult r = eval::computeAte(gt_file, est_file, o);
    fmt::print("ATE ({:6}) rmse {:.4f} m  max {:.4f} m  pairs {}  scale {:.4f}  gt path {:.1f} m  {}\n",
               eval::alignModeName(mode), r.stats.rmse, r.stats.max, r.pairs, r.scale, r.gt_length_m,
               r.failed ? "FAILED" : "ok");
    summary[std::string(eval::alignModeName(mode))] = ateJson(r, o);
  }
  eval::RpeOptions ro;
  ro.delta = 1.0;
  ro.unit = eval::DeltaUnit::Seconds;
  const eval::RpeResult rpe = eval::computeRpe(gt_file, est_file, ro);
  fmt::print("RPE (1 s)  trans rmse {:.4f} m  rot rmse {:.4f} deg  pairs {}\n", rpe.translation.rmse,
             rpe.rotation.rmse, rpe.id_pairs.size());
  writeJson(summary, out / "ate.json");
  if (a.plot) {
    eval::AteOptions o;
    runPlotScript(plotDescription(gt_file, {est_file}, {"example estimate"}, o, "dlvins demo: simulated handheld sequence"),
                  out / "trajectory.png");
    fmt::print("wrote {}\n", (out / "trajectory.png").string());
  }
  fmt::print("wrote {}\n", (out / "ate.json").string());
}

}  // namespace

void registerDemo(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "Run the built-in default job: simulate the default sequence (handheld preset, stereo + IMU), read it back, "
      "evaluate an example estimate against its ground truth and plot it");
  cmd->add_option("--out", args->out, "output folder")->capture_default_str();
  cmd->add_option("--duration", args->duration_s, "length of the simulated sequence [s]")->capture_default_str();
  cmd->add_flag("!--no-plot", args->plot, "skip the plot (no matplotlib needed)");
  cmd->callback([args] { runDemo(*args); });
}

}  // namespace dlvins::app
