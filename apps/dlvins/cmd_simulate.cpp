// dlvins simulate
#include <memory>
#include <optional>
#include <string>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/core/error.h"
#include "dlvins/sim/sequence_writer.h"

namespace dlvins::app {
namespace {

struct SimulateArgs {
  std::string out;
  std::optional<std::string> imu_pose;  ///< --imu-pose "x,y,z,roll_deg,pitch_deg,yaw_deg"; unset: identity
  sim::SimulationOptions options;
  bool mono = false;
  bool stereo = false;
};

void runSimulate(SimulateArgs a) {
  if (a.mono && a.stereo) throw InputError("give --mono or --stereo, not both", {"", 0, "--mono"});
  a.options.stereo = !a.mono;
  if (a.imu_pose) a.options.T_B_I = sim::parsePoseXyzRpyDeg(*a.imu_pose, "--imu-pose");
  a.options.imu.seed = a.options.seed;
  fmt::print("simulating {} s ({}, world {}, {}) into {} ...\n", a.options.motion.duration_s,
             a.options.motion.profile.empty() ? "preset " + a.options.motion.preset : a.options.motion.profile,
             a.options.world.name, a.options.stereo ? "stereo" : "mono", a.out);
  const sim::SimulationReport r = sim::simulateSequence(a.out, a.options);
  fmt::print("wrote {}: {} frames, {} IMU samples, {:.1f} s, path {:.1f} m; rendering {:.1f} s ({:.1f} ms/frame), "
             "total {:.1f} s\n",
             a.out, r.frames, r.imu_samples, r.duration_s, r.path_length_m, r.render_wall_s,
             1e3 * r.render_wall_s / static_cast<double>(std::max<std::size_t>(1, r.frames)), r.total_wall_s);
}

}  // namespace

void registerSimulate(CLI::App& app) {
  auto a = std::make_shared<SimulateArgs>();
  auto& o = a->options;
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Write a synthetic visual-inertial sequence in EuRoC/ASL layout (cam0/cam1 PNG + data.csv + sensor.yaml, "
      "imu0, 17-column ground truth) with exact ground truth, readable by any EuRoC reader.");
  cmd->add_option("--out", a->out, "output folder (replaced only if empty or an earlier simulation)")->required();
  cmd->add_option("--profile", o.motion.profile,
                  "real trajectory to follow (TUM, ASL, ...; its poses are the body frame, z up), e.g. "
                  "../shared/data/euroc_gt_tum/MH_01_easy.txt");
  cmd->add_option("--preset", o.motion.preset, "built-in motion when no --profile: handheld (EuRoC-like wake-up "
                                               "shake + flight), aerial_fast, ground_robot, loop")
      ->capture_default_str();
  cmd->add_option("--world", o.world.name, "room | hall")->capture_default_str();
  cmd->add_option("--duration", o.motion.duration_s, "sequence length [s] (0 = the whole profile)")
      ->capture_default_str();
  cmd->add_option("--start", o.motion.start_s, "skip this much of the profile [s]")->capture_default_str();
  cmd->add_flag("--mono", a->mono, "cam0 only");
  cmd->add_flag("--stereo", a->stereo, "cam0 and cam1 (default)");
  cmd->add_option("--camera", o.camera, "euroc (pinhole radtan 752x480) | fisheye (equidistant 512x512)")
      ->capture_default_str();
  cmd->add_option("--seed", o.seed, "seed of world, noise and biases (same seed, same sequence)")
      ->capture_default_str();
  cmd->add_option("--textures", o.world.textures_dir, "folder of photographs used as textures (default procedural)");
  cmd->add_flag("--noise-free", o.imu.noise_free, "IMU without noise or bias");
  cmd->add_option("--image-noise", o.photometry.noise_sigma, "sensor noise sigma [grey levels]")->capture_default_str();
  cmd->add_option("--exposure-variation", o.exposure_variation, "amplitude of gain changes over time [-]")
      ->capture_default_str();
  cmd->add_option("--motion-blur", o.motion_blur_s, "exposure time for motion blur [s] (0 = off)")
      ->capture_default_str();
  cmd->add_option("--time-offset", o.time_offset_s,
                  "camera-IMU time offset td [s], image stamp + td = IMU time: an image taken at IMU time t "
                  "is stamped t - td (IMU and ground truth keep the IMU clock)")
      ->capture_default_str();
  cmd->add_option("--imu-pose", a->imu_pose,
                  "IMU pose in the body frame T_B_I as \"x,y,z,roll_deg,pitch_deg,yaw_deg\" (metres, then degrees; "
                  "R = Rz(yaw) Ry(pitch) Rx(roll)): IMU samples in the IMU frame at that pose, imu0/sensor.yaml "
                  "T_BS = T_B_I; cameras' T_BS and the ground truth stay in the body frame (default identity)");
  cmd->add_option("--knot-spacing", o.motion.knot_spacing_s, "B-spline knot spacing [s]")->capture_default_str();
  cmd->add_option("--max-gap", o.motion.max_gap_s, "largest accepted gap in the profile [s]")->capture_default_str();
  cmd->add_option("--threads", o.threads, "rendering threads (0 = all cores)")->capture_default_str();
  cmd->callback([a] { runSimulate(*a); });
}

}  // namespace dlvins::app
