#pragma once
/// \file
/// Faults in the data (not in its files): IMU gaps, clock jumps, duplicated or reordered samples,
/// physically impossible values, an IMU stream that ends before the images, camera gaps, stereo
/// partners missing, undecodable frames. Each kind has a named policy (`faults.*` options) with a
/// safe default; every fault is counted and logged with its time (summary.json `faults`, the
/// `fault` column of feature_tracker.csv). No policy integrates a corrupt or missing IMU stretch:
/// a dropped sample leaves a hole the neighbouring good samples span (at most `imu_max_gap_s`), a
/// longer hole restarts the estimator without dead reckoning across it.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dlvins/core/packets.h"
#include "dlvins/core/timestamp.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::pipeline {

enum class FaultKind {
  ImuGap,              ///< consecutive IMU samples further apart than imu_max_gap_s
  ImuClockJump,        ///< the IMU clock stepped by more than imu_clock_jump_s (forward or back)
  ImuDuplicate,        ///< an IMU sample stamped like the one before it
  ImuOutOfOrder,       ///< an IMU sample stamped before the one before it (less than a clock jump)
  ImuOutOfRange,       ///< a non-finite value, or beyond accel_max_mps2 / gyro_max_radps
  ImuEnded,            ///< frames after the last IMU sample (+ imu_max_gap_s): not estimable
  CameraGap,           ///< consecutive frames further apart than camera_max_gap_s
  StereoPartnerMissing, ///< a stereo frame without its cam1 image
  BadFrame,            ///< an image that cannot be decoded (max_bad_frames)
};

/// snake_case name of a kind ("imu_gap", ...): summary.json, the CSV, logs.
const char* name(FaultKind kind);

/// What was done about a fault.
enum class FaultAction {
  Dropped,    ///< the IMU sample was left out
  Restarted,  ///< the estimator was re-initialized after it (the frames in it not estimated)
  Skipped,    ///< the frame(s) were not estimated
  Mono,       ///< the stereo frame was tracked with cam0 alone
  Stopped,    ///< the run stopped there (outputs so far kept; non-zero exit)
  Continued,  ///< counted only (faults.camera_gap=continue)
};
const char* name(FaultAction action);

struct DataFault {
  Timestamp t_ns = 0;  ///< where it happened (the sample's or frame's stamp)
  FaultKind kind = FaultKind::ImuGap;
  FaultAction action = FaultAction::Dropped;
  std::string detail;  ///< e.g. "3.000 s without IMU samples (limit 0.100 s)"
  /// "<time>: <kind> (<action>): <detail>", for logs and error messages.
  std::string describe() const;
};

/// Policies and limits (keys `faults.*`).
struct FaultOptions {
  double imu_max_gap_s = 0.1;      ///< a longer step between IMU samples is a gap [s]
  double imu_clock_jump_s = 10.0;  ///< a longer step forward, or any step back beyond it, is a clock jump [s]
  double accel_max_mps2 = 160.0;   ///< accelerometer range: a larger |a| component is impossible [m/s^2] (16 g)
  double gyro_max_radps = 35.0;    ///< gyroscope range: a larger |w| component is impossible [rad/s] (2000 deg/s)
  double camera_max_gap_s = 1.0;   ///< a longer step between image frames is a camera gap [s]
  std::string imu_gap = "restart";          ///< restart | stop
  std::string imu_clock_jump = "stop";      ///< stop | restart
  std::string imu_out_of_order = "drop";    ///< drop | stop (duplicated and reordered samples)
  std::string imu_out_of_range = "drop";    ///< drop | stop
  std::string imu_ended = "stop";           ///< stop | skip (the frames after the IMU's end)
  /// continue | restart | stop. Continue: on the clip, a 1.5 s gap costs nothing (ATE 3.6 mm vs
  /// 3.8 fault-free); restart re-places the new window by 1.5 s of dead reckoning (64 mm).
  std::string camera_gap = "continue";
  std::string stereo_partner = "mono";      ///< mono | skip | stop
};
void describeOptions(config::OptionScope& scope, FaultOptions& options);

/// Checks IMU samples in arrival order against the last accepted one.
class ImuGuard {
 public:
  enum class Verdict {
    Accept,   ///< integrate it
    Drop,     ///< leave it out (fault() says why)
    Restart,  ///< integrate it, but only after restarting the estimator (a gap or a clock jump before it)
    Stop,     ///< stop the run here
  };
  explicit ImuGuard(FaultOptions options) : o_(std::move(options)) {}
  Verdict check(const ImuSample& s);
  /// The fault of the last check that did not accept (its action filled in).
  const DataFault& fault() const { return fault_; }
  /// Stamp of the last accepted sample (nullopt before any).
  std::optional<Timestamp> last() const { return last_; }

 private:
  Verdict refuse(const ImuSample& s, FaultKind kind, const std::string& policy, std::string detail);
  FaultOptions o_;
  std::optional<Timestamp> last_;
  DataFault fault_;
};

/// Per-kind counts of `faults` ("imu_gap": 1, ...), for summary.json.
std::map<std::string, int> countFaults(const std::vector<DataFault>& faults);

}  // namespace dlvins::pipeline
