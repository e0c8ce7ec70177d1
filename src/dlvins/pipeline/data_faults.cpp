#include "dlvins/pipeline/data_faults.h"

#include <cmath>

#include <fmt/format.h>

#include "dlvins/config/option_registry.h"

namespace dlvins::pipeline {

const char* name(FaultKind kind) {
  switch (kind) {
    case FaultKind::ImuGap: return "imu_gap";
    case FaultKind::ImuClockJump: return "imu_clock_jump";
    case FaultKind::ImuDuplicate: return "imu_duplicate";
    case FaultKind::ImuOutOfOrder: return "imu_out_of_order";
    case FaultKind::ImuOutOfRange: return "imu_out_of_range";
    case FaultKind::ImuEnded: return "imu_ended";
    case FaultKind::CameraGap: return "camera_gap";
    case FaultKind::StereoPartnerMissing: return "stereo_partner_missing";
    case FaultKind::BadFrame: return "bad_frame";
  }
  return "unknown";
}

const char* name(FaultAction action) {
  switch (action) {
    case FaultAction::Dropped: return "dropped";
    case FaultAction::Restarted: return "restarted";
    case FaultAction::Skipped: return "skipped";
    case FaultAction::Mono: return "tracked with cam0 alone";
    case FaultAction::Stopped: return "stopped";
    case FaultAction::Continued: return "continued";
  }
  return "unknown";
}

std::string DataFault::describe() const {
  return fmt::format("{}: {} ({}): {}", formatSeconds(t_ns), name(kind), name(action), detail);
}

void describeOptions(config::OptionScope& s, FaultOptions& o) {
  s.add("imu_max_gap_s", o.imu_max_gap_s, "a longer step between IMU samples is a gap (faults.imu_gap) [s]")
      .greaterThan(0.0);
  s.add("imu_clock_jump_s", o.imu_clock_jump_s,
        "a longer step forward, or a step back beyond it, is a clock jump (faults.imu_clock_jump) [s]")
      .greaterThan(0.0);
  s.add("accel_max_mps2", o.accel_max_mps2,
        "accelerometer range: a sample with a larger component is impossible (faults.imu_out_of_range) [m/s^2]")
      .greaterThan(0.0);
  s.add("gyro_max_radps", o.gyro_max_radps,
        "gyroscope range: a sample with a larger component is impossible (faults.imu_out_of_range) [rad/s]")
      .greaterThan(0.0);
  s.add("camera_max_gap_s", o.camera_max_gap_s, "a longer step between image frames is a camera gap [s]")
      .greaterThan(0.0);
  s.add("imu_gap", o.imu_gap,
        "an IMU gap: restart (the frames in it are not estimated, the estimator re-initializes after it, no dead "
        "reckoning across it) or stop (the run ends there, non-zero exit)")
      .oneOf({"restart", "stop"});
  s.add("imu_clock_jump", o.imu_clock_jump, "an IMU clock jump: stop, or restart as after a gap")
      .oneOf({"stop", "restart"});
  s.add("imu_out_of_order", o.imu_out_of_order, "a duplicated or reordered IMU sample: drop it, or stop")
      .oneOf({"drop", "stop"});
  s.add("imu_out_of_range", o.imu_out_of_range, "a non-finite or out-of-range IMU sample: drop it, or stop")
      .oneOf({"drop", "stop"});
  s.add("imu_ended", o.imu_ended,
        "frames after the IMU stream ended: stop (non-zero exit) or skip (counted, exit 0); neither estimates them")
      .oneOf({"stop", "skip"});
  s.add("camera_gap", o.camera_gap,
        "a camera gap: continue (counted; one IMU interval across it), restart (re-initialize, placed by IMU dead "
        "reckoning across it), or stop")
      .oneOf({"continue", "restart", "stop"});
  s.add("stereo_partner", o.stereo_partner,
        "a stereo frame without its cam1 image: mono (track it with cam0 alone), skip it, or stop")
      .oneOf({"mono", "skip", "stop"});
}

ImuGuard::Verdict ImuGuard::refuse(const ImuSample& s, FaultKind kind, const std::string& policy, std::string detail) {
  fault_ = DataFault{s.t_ns, kind, FaultAction::Dropped, std::move(detail)};
  if (policy == "stop") {
    fault_.action = FaultAction::Stopped;
    return Verdict::Stop;
  }
  if (policy == "restart") {
    fault_.action = FaultAction::Restarted;
    last_ = s.t_ns;  // the new time line
    return Verdict::Restart;
  }
  return Verdict::Drop;
}

ImuGuard::Verdict ImuGuard::check(const ImuSample& s) {
  const auto beyond = [](const Eigen::Vector3d& v, double limit) {
    return !v.allFinite() || v.cwiseAbs().maxCoeff() > limit;
  };
  if (beyond(s.acc, o_.accel_max_mps2) || beyond(s.gyr, o_.gyro_max_radps))
    return refuse(s, FaultKind::ImuOutOfRange, o_.imu_out_of_range,
                  fmt::format("a = ({:.4g}, {:.4g}, {:.4g}) m/s^2, w = ({:.4g}, {:.4g}, {:.4g}) rad/s (limits {:g}, {:g})",
                              s.acc.x(), s.acc.y(), s.acc.z(), s.gyr.x(), s.gyr.y(), s.gyr.z(), o_.accel_max_mps2,
                              o_.gyro_max_radps));
  if (!last_) {
    last_ = s.t_ns;
    return Verdict::Accept;
  }
  const double dt = toSeconds(s.t_ns - *last_);
  if (s.t_ns == *last_)
    return refuse(s, FaultKind::ImuDuplicate, o_.imu_out_of_order, "stamped like the sample before it");
  if (std::abs(dt) > o_.imu_clock_jump_s)
    return refuse(s, FaultKind::ImuClockJump, o_.imu_clock_jump,
                  fmt::format("the IMU clock stepped by {:+.3f} s (limit {:g} s)", dt, o_.imu_clock_jump_s));
  if (dt < 0.0)
    return refuse(s, FaultKind::ImuOutOfOrder, o_.imu_out_of_order,
                  fmt::format("{:.3f} s before the sample before it", -dt));
  if (dt > o_.imu_max_gap_s)
    return refuse(s, FaultKind::ImuGap, o_.imu_gap,
                  fmt::format("{:.3f} s without IMU samples (limit {:g} s)", dt, o_.imu_max_gap_s));
  last_ = s.t_ns;
  return Verdict::Accept;
}

std::map<std::string, int> countFaults(const std::vector<DataFault>& faults) {
  std::map<std::string, int> out;
  for (const auto& f : faults) ++out[name(f.kind)];
  return out;
}

}  // namespace dlvins::pipeline
