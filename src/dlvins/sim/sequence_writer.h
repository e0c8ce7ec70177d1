#pragma once
/// \file
/// `dlvins simulate`: motion -> IMU + rendered stereo images -> a complete EuRoC/ASL folder with
/// exact ground truth (p, q, v, b_w, b_a), readable unchanged by any EuRoC reader.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/se3.h"
#include "dlvins/sim/imu_synthesizer.h"
#include "dlvins/sim/motion_profile.h"
#include "dlvins/sim/renderer.h"
#include "dlvins/sim/world.h"

namespace dlvins::sim {

struct SimulationOptions {
  MotionOptions motion;  ///< the body frame B's trajectory (ground truth stays the body pose)
  WorldOptions world;
  ImuSynthOptions imu;
  /// Pose of the IMU in the body frame (maps IMU-frame points into B; translation [m]). The IMU
  /// samples are those of an IMU at this pose, in its own frame, and imu0/sensor.yaml's T_BS is
  /// this; cameras keep T_BS = T_B_C and the ground truth the body pose and velocity, so a reader
  /// must use cameras relative to the IMU, T_I_C = T_B_I^-1 T_B_C, and output T_W_B = T_W_I T_B_I^-1.
  /// Identity (default): the IMU frame is the body frame, exactly as before.
  SE3 T_B_I;
  /// "euroc" (EuRoC's pinhole + radial-tangential cam0/cam1, 752x480) or "fisheye" (equidistant
  /// KB4, TUM-VI-like 512x512, same extrinsics). InputError (field "--camera") otherwise.
  std::string camera = "euroc";
  bool stereo = true;
  double camera_rate_hz = 20.0;
  /// Camera-IMU time offset td [s], convention image stamp + td = IMU time: an image rendered at
  /// IMU-clock time t is stamped t - td (cam0/cam1 data.csv and file names); IMU and ground truth
  /// stay in the IMU clock. Frames whose stamp would fall outside the IMU's span are left out.
  double time_offset_s = 0.0;
  PhotometricOptions photometry;
  double exposure_variation = 0.15;  ///< amplitude of the slow gain changes over time [-]
  double motion_blur_s = 0.0;        ///< exposure time for motion blur [s]; 0 = sharp images
  int blur_samples = 5;              ///< poses averaged per blurred image
  std::uint64_t seed = 1;
  int threads = 0;                   ///< rendering threads; 0 = all cores
};

struct SimulationReport {
  std::size_t frames = 0;
  std::size_t imu_samples = 0;
  double duration_s = 0.0;
  double path_length_m = 0.0;
  double render_wall_s = 0.0;  ///< rendering + PNG writing
  double total_wall_s = 0.0;
};

/// The pose with translation `t` [m] and rotation R = Rz(yaw) Ry(pitch) Rx(roll) (angles in
/// degrees, roll about x first).
SE3 poseFromXyzRpyDeg(const Eigen::Vector3d& t, double roll_deg, double pitch_deg, double yaw_deg);

/// Parses "x,y,z,roll_deg,pitch_deg,yaw_deg" (metres, then degrees; see poseFromXyzRpyDeg), as
/// given to `dlvins simulate --imu-pose`. InputError naming `field` when there are not six
/// values or one is not a finite number.
SE3 parsePoseXyzRpyDeg(const std::string& text, const std::string& field = "--imu-pose");

/// The built-in cameras (EuRoC's calibration, copied from its cam0/cam1 sensor.yaml).
std::vector<camera::CameraCalibration> builtinCameras(const std::string& name, bool stereo);

/// Writes the sequence into `out` (creating it). The work happens in a sibling temporary folder
/// that is renamed at the end, so a failed run leaves nothing that looks like a sequence. An
/// existing `out` is replaced only if it is empty or an earlier dlvins simulation.
SimulationReport simulateSequence(const std::filesystem::path& out, const SimulationOptions& options);

}  // namespace dlvins::sim
