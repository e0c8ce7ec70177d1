#include "dlvins/sim/motion_profile.h"

#include <cmath>
#include <functional>
#include <numbers>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/io/trajectory_io.h"

namespace dlvins::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr Timestamp kPresetEpochNs = 1'500'000'000'000'000'000LL;  // stamps look like real ones (2017)

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
}

/// EuRoC body axes: x up, y right, z forward. Heading psi (about world z), pitch and roll small.
Eigen::Quaterniond bodyAttitude(double psi, double pitch, double roll) {
  Eigen::Matrix3d R;
  const Eigen::Vector3d forward(std::cos(psi), std::sin(psi), 0.0);
  const Eigen::Vector3d up(0.0, 0.0, 1.0);
  const Eigen::Vector3d right = forward.cross(up);
  R.col(0) = up;
  R.col(1) = right;
  R.col(2) = forward;
  // Pitch about the right axis, roll about the forward axis (both in the body frame).
  const Eigen::Matrix3d local = so3::exp(Eigen::Vector3d(0.0, pitch, 0.0)) * so3::exp(Eigen::Vector3d(0.0, 0.0, roll));
  return Eigen::Quaterniond(R * local).normalized();
}

using PresetFn = std::function<SE3(double)>;

SE3 lissajousFlight(double t, double sx, double sy, double sz, double speed, double bank) {
  const double wx = 0.11 * speed, wy = 0.17 * speed, wz = 0.07 * speed;
  const Eigen::Vector3d p(sx * std::sin(wx * t), sy * std::sin(wy * t + 0.5), 1.3 + sz * std::sin(wz * t));
  const Eigen::Vector3d v(sx * wx * std::cos(wx * t), sy * wy * std::cos(wy * t + 0.5), sz * wz * std::cos(wz * t));
  const Eigen::Vector3d a(-sx * wx * wx * std::sin(wx * t), -sy * wy * wy * std::sin(wy * t + 0.5), 0.0);
  const double psi = std::atan2(v.y(), v.x());
  const double lateral = (v.x() * a.y() - v.y() * a.x()) / std::max(0.3, v.head<2>().norm());
  return {bodyAttitude(psi, 0.15 * std::sin(0.4 * t), bank * lateral), p};
}

SE3 handheld(double t) {
  // 0-2 s static, 2-8 s wake-up shake, then a slow flight (EuRoC MH-like), blended smoothly.
  const Eigen::Vector3d home(0.0, 0.0, 1.0);
  const double shake = smoothstep((t - 2.0) / 0.5) * (1.0 - smoothstep((t - 7.5) / 0.5));
  const Eigen::Vector3d dp(0.12 * std::sin(2 * kPi * 1.1 * t), 0.10 * std::sin(2 * kPi * 0.9 * t + 1.0),
                           0.15 * std::sin(2 * kPi * 1.3 * t + 2.0));
  const Eigen::Vector3d dr(0.25 * std::sin(2 * kPi * 0.8 * t + 0.3), 0.30 * std::sin(2 * kPi * 1.2 * t),
                           0.20 * std::sin(2 * kPi * 1.0 * t + 1.7));
  const double fly = smoothstep((t - 8.0) / 3.0);
  const double tf = std::max(0.0, t - 8.0);
  const SE3 flight = lissajousFlight(tf, 3.0, 2.0, 0.4, 0.8, 0.1);
  const SE3 start = lissajousFlight(0.0, 3.0, 2.0, 0.4, 0.8, 0.1);
  const Eigen::Vector3d p = home + shake * dp + fly * (flight.translation() - start.translation());
  const Eigen::Quaterniond q = start.quaternion().slerp(fly, flight.quaternion()) * so3::expQuat(shake * dr);
  return {q, p};
}

SE3 aerialFast(double t) { return lissajousFlight(t, 6.0, 4.0, 0.8, 3.0, 0.25); }

SE3 groundRobot(double t) {
  // 0.5 m/s forward with gentle heading changes; camera height 0.4 m; small vibration.
  const double psi = 0.25 * std::sin(0.05 * t) + 0.1 * std::sin(0.13 * t);
  // Position integrates the heading (midpoint rule, 5 cm steps): the robot moves where it faces.
  const int steps = std::max(1, static_cast<int>(t / 0.05));
  const double h = t / steps;
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  for (int k = 0; k < steps; ++k) {
    const double tm = (k + 0.5) * h;
    const double pm = 0.25 * std::sin(0.05 * tm) + 0.1 * std::sin(0.13 * tm);
    xy += 0.5 * h * Eigen::Vector2d(std::cos(pm), std::sin(pm));
  }
  const double bump = 0.004 * std::sin(2 * kPi * 3.0 * t);
  return {bodyAttitude(psi, 0.01 * std::sin(2 * kPi * 1.7 * t), 0.01 * std::sin(2 * kPi * 2.3 * t)),
          Eigen::Vector3d(xy.x(), xy.y(), 0.4 + bump)};
}

SE3 loop(double t) {
  // Radius 3 m, one lap per 20 s, camera looking ahead along the circle with a gentle bob. It
  // starts at rest (as real sequences do: stereo VIO initializes from a static IMU) and speeds up
  // over a few seconds: the circle phase is w * (t - tau * (1 - exp(-t / tau))) after the rest, so
  // laps repeat every 20 s once at speed (the same place, heading and bob at the same phase).
  constexpr double kRest = 2.0, kTau = 1.5;
  const double w = 2 * kPi / 20.0;
  const double s = std::max(0.0, t - kRest);
  const double phase = w * (s - kTau * (1.0 - std::exp(-s / kTau)));
  const Eigen::Vector3d p(3.0 * std::cos(phase), 3.0 * std::sin(phase), 1.2 + 0.2 * std::sin(2 * phase));
  const double psi = phase + kPi / 2;
  return {bodyAttitude(psi, 0.05 * std::sin(3 * phase), 0.1), p};
}

PresetFn presetByName(const std::string& name) {
  if (name == "handheld") return handheld;
  if (name == "aerial_fast") return aerialFast;
  if (name == "ground_robot") return groundRobot;
  if (name == "loop") return loop;
  throw InputError(fmt::format("unknown preset '{}' (known: handheld, aerial_fast, ground_robot, loop)", name),
                   {"", 0, "--preset"});
}

}  // namespace

std::vector<std::string> motionPresetNames() { return {"handheld", "aerial_fast", "ground_robot", "loop"}; }

Motion buildMotion(const MotionOptions& o) {
  if (!(o.knot_spacing_s >= 0.005 && o.knot_spacing_s <= 1.0))
    throw InputError("must be in [0.005, 1] s", {"", 0, "--knot-spacing"});
  if (!(o.duration_s >= 0.0)) throw InputError("must be >= 0", {"", 0, "--duration"});
  if (!(o.start_s >= 0.0)) throw InputError("must be >= 0", {"", 0, "--start"});
  const Timestamp dt = fromSeconds(o.knot_spacing_s);
  std::vector<Timestamp> stamps;
  std::vector<SE3> poses;
  Timestamp begin = 0, end = 0;
  if (o.profile.empty()) {
    const PresetFn fn = presetByName(o.preset);
    if (o.duration_s <= 0.0) throw InputError("presets need a duration > 0", {"", 0, "--duration"});
    // Sample at 100 Hz over the requested span plus margin for the spline's end knots.
    begin = kPresetEpochNs + fromSeconds(o.start_s);
    end = begin + fromSeconds(o.duration_s);
    for (Timestamp t = begin - 2 * dt; t <= end + 2 * dt; t += 10'000'000) {
      stamps.push_back(t);
      poses.push_back(fn(toSeconds(t - kPresetEpochNs)));
    }
  } else {
    const io::Trajectory traj = io::readTrajectory(o.profile);
    if (traj.index_stamps)
      throw InputError("a motion profile needs timestamps (KITTI files have none)", {o.profile, 0, ""});
    if (!traj.has_orientation)
      throw InputError("a motion profile needs orientations (this file has positions only)", {o.profile, 0, ""});
    begin = traj.stamps.front() + fromSeconds(o.start_s);
    end = o.duration_s > 0.0 ? begin + fromSeconds(o.duration_s) : traj.stamps.back();
    const double available = toSeconds(traj.stamps.back() - begin);
    const double needed = std::max(o.duration_s, 4.0 * o.knot_spacing_s);
    if (available + 1e-9 < needed)
      throw InputError(fmt::format("profile is too short: {:.2f} s left after --start {} s, {:.2f} s needed",
                                   available, o.start_s, needed),
                       {o.profile, 0, "--duration"});
    for (std::size_t i = 0; i < traj.size(); ++i) {
      if (traj.stamps[i] < begin - 2 * dt || traj.stamps[i] > end + 2 * dt) continue;
      if (!stamps.empty() && toSeconds(traj.stamps[i] - stamps.back()) > o.max_gap_s)
        throw InputError(fmt::format("gap of {:.3f} s since the previous pose exceeds --max-gap {} s",
                                     toSeconds(traj.stamps[i] - stamps.back()), o.max_gap_s),
                         {o.profile, traj.lines[i], "timestamp"});
      stamps.push_back(traj.stamps[i]);
      poses.push_back(traj.poses[i]);
    }
  }
  Motion motion{BSplineSE3::fit(stamps, poses, dt), begin, end};
  motion.begin_ns = std::max(motion.begin_ns, motion.spline.beginTime());
  motion.end_ns = std::min(motion.end_ns, motion.spline.endTime());
  return motion;
}

}  // namespace dlvins::sim
