#pragma once
/// \file
/// The progress line of a long `dlvins run` on a terminal: frames done (of how many), frames/s,
/// whether initialized, resets, faults in the data, time left. Rewritten in place on stderr at
/// most four times a second; silent when stderr is not a terminal or with --quiet.

#include <chrono>

#include "dlvins/pipeline/runner.h"

namespace dlvins::app {

class ProgressLine {
 public:
  /// `enabled` false: nothing is ever printed.
  explicit ProgressLine(bool enabled);
  /// Whether stderr is a terminal (where a progress line belongs).
  static bool stderrIsTerminal();
  /// Called after every frame (from the estimator's thread).
  void update(const pipeline::RunProgress& p);
  /// Clears the line (before the run's closing message).
  void finish();
  /// The line for `p` after `elapsed_s` seconds (exposed for tests).
  static std::string format(const pipeline::RunProgress& p, double elapsed_s);

 private:
  bool enabled_;
  bool shown_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace dlvins::app
