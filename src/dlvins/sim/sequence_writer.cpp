#include "dlvins/sim/sequence_writer.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <exception>
#include <mutex>
#include <numbers>
#include <string_view>
#include <thread>

#include <fmt/format.h>
#include <unistd.h>

#include "dlvins/camera/camera_yaml.h"
#include "dlvins/core/error.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/io/image_io.h"
#include "dlvins/io/calibration_folder.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/trajectory_io.h"

namespace dlvins::sim {
namespace fs = std::filesystem;

namespace {

constexpr const char* kMarker = "dlvins_simulation.yaml";

Eigen::Matrix4d rowMajor(const double (&v)[16]) {
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = v[4 * r + c];
  return T;
}

/// Deterministic per-image random stream, independent of thread scheduling.
std::uint64_t imageSeed(std::uint64_t seed, std::size_t frame, std::size_t cam) {
  std::uint64_t x = seed * 0x9E3779B97F4A7C15ULL ^ (frame * 0xBF58476D1CE4E5B9ULL + cam * 0x94D049BB133111EBULL);
  x ^= x >> 31;
  return x * 0xD6E8FEB86659FD93ULL;
}

double gainAt(const SimulationOptions& o, double t, std::size_t cam) {
  const double a = o.exposure_variation;
  return o.photometry.gain * (1.0 + a * std::sin(2.0 * std::numbers::pi * t / 9.7 + 0.3) +
                              0.4 * a * std::sin(2.0 * std::numbers::pi * t / 3.1)) *
         (cam == 0 ? 1.0 : 0.96);
}

void prepareOutput(const fs::path& out) {
  std::error_code ec;
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out)) throw InputError("exists and is not a folder", {out.string(), 0, "--out"});
    const bool empty = fs::is_empty(out, ec);
    if (!empty && !fs::exists(out / kMarker))
      throw InputError("exists, is not empty and is not a dlvins simulation; refusing to replace it",
                       {out.string(), 0, "--out"});
  }
  const fs::path parent = fs::absolute(out).parent_path();
  fs::create_directories(parent, ec);
  if (ec || ::access(parent.c_str(), W_OK) != 0)
    throw InputError("output folder is not writable", {parent.string(), 0, "--out"});
}

// imu0/sensor.yaml in EuRoC's layout (io::writeImuSensorYaml), zero noise for a noise-free IMU.
void writeImuSensorYaml(const ImuSynthOptions& imu, const SE3& T_B_I, const fs::path& path) {
  ImuCalibration calib;
  calib.T_B_I = T_B_I;
  calib.rate_hz = imu.rate_hz;
  if (imu.noise_free) {
    calib.noise.gyro_noise_density = calib.noise.gyro_random_walk = 0.0;
    calib.noise.accel_noise_density = calib.noise.accel_random_walk = 0.0;
  } else {
    calib.noise = imu.noise;
  }
  io::writeImuSensorYaml(calib, path, "dlvins simulated IMU (EuRoC ADIS16448 noise model)");
}

}  // namespace

SE3 poseFromXyzRpyDeg(const Eigen::Vector3d& t, double roll_deg, double pitch_deg, double yaw_deg) {
  const double k = std::numbers::pi / 180.0;
  const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw_deg * k, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(pitch_deg * k, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(roll_deg * k, Eigen::Vector3d::UnitX());
  return {q, t};
}

SE3 parsePoseXyzRpyDeg(const std::string& text, const std::string& field) {
  constexpr const char* kLayout = "x,y,z,roll_deg,pitch_deg,yaw_deg";
  std::vector<double> values;
  std::size_t begin = 0;
  while (true) {
    const std::size_t comma = std::min(text.find(',', begin), text.size());
    std::string_view item(text.data() + begin, comma - begin);
    while (!item.empty() && std::isspace(static_cast<unsigned char>(item.front()))) item.remove_prefix(1);
    while (!item.empty() && std::isspace(static_cast<unsigned char>(item.back()))) item.remove_suffix(1);
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(item.data(), item.data() + item.size(), value);
    if (item.empty() || ec != std::errc() || ptr != item.data() + item.size() || !std::isfinite(value))
      throw InputError(fmt::format("'{}' is not a number (value {} of {}; translation in metres, angles in degrees)",
                                   item, values.size() + 1, kLayout),
                       {"", 0, field});
    values.push_back(value + 0.0);  // + 0.0: "-0" reads as 0, so an all-zero pose is the exact identity
    if (comma == text.size()) break;
    begin = comma + 1;
  }
  if (values.size() != 6)
    throw InputError(fmt::format("expected 6 comma-separated numbers {}, got {} in '{}'", kLayout, values.size(), text),
                     {"", 0, field});
  return poseFromXyzRpyDeg({values[0], values[1], values[2]}, values[3], values[4], values[5]);
}

std::vector<camera::CameraCalibration> builtinCameras(const std::string& name, bool stereo) {
  // EuRoC MH_01 cam0 / cam1 (VI-Sensor MT9M034), from their sensor.yaml files.
  static const double kTBC0[16] = {0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
                                   0.999557249008,  0.0149672133247, 0.025715529948,   -0.064676986768,
                                   -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
                                   0.0, 0.0, 0.0, 1.0};
  static const double kTBC1[16] = {0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
                                   0.999598781151,  0.0130119051815, 0.0251588363115, 0.0453689425024,
                                   -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,
                                   0.0, 0.0, 0.0, 1.0};
  std::vector<camera::CameraCalibration> cams;
  for (int c = 0; c < (stereo ? 2 : 1); ++c) {
    camera::CameraCalibration cal;
    cal.name = fmt::format("cam{}", c);
    cal.rate_hz = 20.0;
    cal.T_B_C = SE3::fromMatrix(rowMajor(c == 0 ? kTBC0 : kTBC1));
    if (name == "euroc") {
      cal.model = c == 0 ? camera::makeCameraModel("pinhole-radtan", 752, 480,
                                                   {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907,
                                                    0.00019359, 1.76187114e-05})
                         : camera::makeCameraModel("pinhole-radtan", 752, 480,
                                                   {457.587, 456.134, 379.999, 255.238, -0.28368365, 0.07451284,
                                                    -0.00010473, -3.55590700e-05});
    } else if (name == "fisheye") {
      // TUM-VI cam0/cam1-like Kannala-Brandt intrinsics at 512x512.
      cal.model = c == 0 ? camera::makeCameraModel("equidistant", 512, 512,
                                                   {190.978, 190.973, 254.932, 256.897, 0.00348239, 0.000715035,
                                                    -0.00205324, 0.000202937})
                         : camera::makeCameraModel("equidistant", 512, 512,
                                                   {190.442, 190.434, 252.597, 254.917, 0.00340032, 0.00176604,
                                                    -0.00266649, 0.000329402});
    } else {
      throw InputError(fmt::format("unknown camera '{}' (known: euroc, fisheye)", name), {"", 0, "--camera"});
    }
    cams.push_back(std::move(cal));
  }
  return cams;
}

SimulationReport simulateSequence(const fs::path& out, const SimulationOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  if (!(o.camera_rate_hz > 0.0 && o.camera_rate_hz <= 1000.0))
    throw InputError("must be in (0, 1000] Hz", {"", 0, "--camera-rate"});
  if (o.motion_blur_s < 0.0) throw InputError("must be >= 0", {"", 0, "--motion-blur"});
  if (!(std::abs(o.time_offset_s) <= 1.0)) throw InputError("must be within [-1, 1] s", {"", 0, "--time-offset"});
  const std::vector<camera::CameraCalibration> cams = builtinCameras(o.camera, o.stereo);
  const Motion motion = buildMotion(o.motion);
  prepareOutput(out);

  // Sample the motion: IMU and ground truth on the IMU grid, camera frames on every k-th IMU stamp.
  // The ground truth is the body pose and velocity; the IMU is at o.T_B_I in the body.
  const ImuSequence imu = synthesizeImu(motion.spline, motion.begin_ns, motion.end_ns, o.imu, o.T_B_I);
  io::Trajectory gt;
  gt.states.emplace();
  std::vector<Eigen::Vector3d> positions;
  for (std::size_t i = 0; i < imu.samples.size(); ++i) {
    const SplineSample s = motion.spline.sample(imu.samples[i].t_ns);
    gt.stamps.push_back(imu.samples[i].t_ns);
    gt.poses.push_back(s.T_W_B);
    gt.states->velocity.push_back(s.v_W);
    gt.states->gyro_bias.push_back(imu.gyro_bias[i]);
    gt.states->accel_bias.push_back(imu.accel_bias[i]);
    for (const auto& cam : cams) positions.push_back((s.T_W_B * cam.T_B_C).translation());
  }
  // Frames at IMU-clock times `frames`, stamped `frames - td` (stamps kept inside the IMU span).
  const Timestamp frame_step = fromSeconds(1.0 / o.camera_rate_hz);
  const Timestamp td_ns = fromSeconds(o.time_offset_s);
  std::vector<Timestamp> frames;
  for (Timestamp t = motion.begin_ns; t <= motion.end_ns; t += frame_step)
    if (t - td_ns >= motion.begin_ns && t - td_ns <= motion.end_ns) frames.push_back(t);

  WorldOptions world_options = o.world;
  world_options.seed = o.seed;
  const auto world = World::build(positions, world_options);

  // Everything goes into a temporary sibling folder first.
  const fs::path final_dir = fs::absolute(out);
  const fs::path tmp = final_dir.parent_path() / fmt::format(".{}.partial-{}", final_dir.filename().string(), ::getpid());
  fs::remove_all(tmp);
  const fs::path mav0 = tmp / "mav0";
  try {
    for (std::size_t c = 0; c < cams.size(); ++c) fs::create_directories(mav0 / cams[c].name / "data");
    fs::create_directories(mav0 / "imu0");
    fs::create_directories(mav0 / "state_groundtruth_estimate0");

    std::vector<std::unique_ptr<Renderer>> renderers;
    for (const auto& cam : cams) renderers.push_back(std::make_unique<Renderer>(world, cam.model));
    const auto t_render = std::chrono::steady_clock::now();
    std::atomic<std::size_t> next{0};
    std::exception_ptr failure;
    std::mutex failure_mutex;
    const int threads = o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
    {
      std::vector<std::jthread> workers;
      for (int w = 0; w < threads; ++w) {
        workers.emplace_back([&] {
          std::vector<float> radiance;
          std::vector<SE3> poses;
          Image8U image;
          try {
            for (std::size_t k = next++; k < frames.size(); k = next++) {
              for (std::size_t c = 0; c < cams.size(); ++c) {
                poses.clear();
                const int n = o.motion_blur_s > 0.0 ? std::max(2, o.blur_samples) : 1;
                for (int j = 0; j < n; ++j) {
                  const double off = n == 1 ? 0.0 : o.motion_blur_s * (static_cast<double>(j) / (n - 1) - 0.5);
                  poses.push_back(motion.spline.pose(frames[k] + fromSeconds(off)) * cams[c].T_B_C);
                }
                renderers[c]->renderRadiance(poses, radiance, nullptr);
                PhotometricOptions photometry = o.photometry;
                photometry.gain = gainAt(o, toSeconds(frames[k] - motion.begin_ns), c);
                // Keyed by the frame's place on the camera grid, so a time offset that leaves out a
                // first frame does not change the noise of the others.
                const auto grid = static_cast<std::size_t>((frames[k] - motion.begin_ns) / frame_step);
                std::mt19937_64 rng(imageSeed(o.seed, grid, c));
                renderers[c]->expose(radiance, photometry, rng, image);
                io::writePng(image, mav0 / cams[c].name / "data" / fmt::format("{}.png", frames[k] - td_ns));
              }
            }
          } catch (...) {
            std::lock_guard lock(failure_mutex);
            if (!failure) failure = std::current_exception();
            next = frames.size();
          }
        });
      }
    }
    if (failure) std::rethrow_exception(failure);
    const double render_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_render).count();

    for (const auto& cam : cams) {
      fmt::memory_buffer b;
      fmt::format_to(std::back_inserter(b), "#timestamp [ns],filename\n");
      for (const Timestamp t : frames) fmt::format_to(std::back_inserter(b), "{},{}.png\n", t - td_ns, t - td_ns);
      writeFileAtomically(mav0 / cam.name / "data.csv", std::string_view(b.data(), b.size()));
      camera::saveEurocSensorYaml(cam, mav0 / cam.name / "sensor.yaml",
                                  fmt::format("dlvins simulated {} ({})", cam.name, o.camera));
    }
    io::writeEurocImuCsv(imu.samples, mav0 / "imu0/data.csv");
    writeImuSensorYaml(o.imu, o.T_B_I, mav0 / "imu0/sensor.yaml");
    io::writeTrajectory(gt, mav0 / "state_groundtruth_estimate0/data.csv", io::TrajectoryFormat::Asl);
    const bool imu_is_body = o.T_B_I.translation().isZero(0.0) && o.T_B_I.quaternion().vec().isZero(0.0);
    writeFileAtomically(mav0 / "body.yaml", imu_is_body ? "comment: dlvins simulated body (IMU frame)\n"
                                                        : "comment: dlvins simulated body (IMU at imu0 T_BS)\n");
    writeFileAtomically(
        tmp / kMarker,
        fmt::format("# Written by dlvins simulate; its presence lets a later run replace this folder.\n"
                    "profile: \"{}\"\npreset: {}\nworld: {}\ncamera: {}\nstereo: {}\nseed: {}\nduration_s: {}\n"
                    "noise_free_imu: {}\nmotion_blur_s: {}\ntime_offset_s: {}\nframes: {}\n",
                    o.motion.profile, o.motion.profile.empty() ? o.motion.preset : "", o.world.name, o.camera,
                    o.stereo, o.seed, motion.durationS(), o.imu.noise_free, o.motion_blur_s, o.time_offset_s, frames.size()));

    // Swap into place: the old sequence (if any) goes only after the new one is complete.
    std::error_code ec;
    if (fs::exists(final_dir)) {
      const fs::path old = final_dir.parent_path() / fmt::format(".{}.old-{}", final_dir.filename().string(), ::getpid());
      fs::rename(final_dir, old);
      fs::rename(tmp, final_dir);
      fs::remove_all(old, ec);
    } else {
      fs::rename(tmp, final_dir);
    }
    SimulationReport r;
    r.frames = frames.size();
    r.imu_samples = imu.samples.size();
    r.duration_s = motion.durationS();
    r.path_length_m = gt.pathLength();
    r.render_wall_s = render_s;
    r.total_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    return r;
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace dlvins::sim
