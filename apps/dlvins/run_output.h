#pragma once
/// \file
/// The output folder of `dlvins run`: checked writable and locked against a second run before
/// any work starts, the previous run's trajectories removed (a run that estimates nothing leaves
/// none behind), the odometry streamed and flushed per pose into odometry.tum.part (what a crash
/// or a kill leaves), which writeRunOutputs replaces by odometry.tum at the end. The per-frame
/// logs stream the same way (pipeline::FrameLogWriter: feature_tracker.csv.part, ...).

#include <cstdio>
#include <filesystem>

#include "dlvins/core/se3.h"
#include "dlvins/core/timestamp.h"

namespace dlvins::app {

class RunOutput {
 public:
  /// Creates `dir`, takes its lock (.dlvins-run.lock, flock) and checks that files can be written
  /// there. InputError naming the folder when it cannot be written or another run holds it.
  explicit RunOutput(const std::filesystem::path& dir);
  ~RunOutput();
  RunOutput(const RunOutput&) = delete;
  RunOutput& operator=(const RunOutput&) = delete;

  /// Removes the trajectories and summary of an earlier run in the folder and opens the stream.
  void begin();
  /// Appends a pose to odometry.tum.part and flushes it.
  void pose(Timestamp t, const SE3& T_W_B);
  /// Closes the stream; `keep_partial` false removes odometry.tum.part (the full file is written).
  void end(bool keep_partial);
  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path partial() const { return dir_ / "odometry.tum.part"; }

 private:
  std::filesystem::path dir_;
  int lock_fd_ = -1;
  std::FILE* stream_ = nullptr;
};

}  // namespace dlvins::app
