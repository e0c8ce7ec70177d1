#pragma once
/// \file
/// The per-frame logs of a run, row by row: feature_tracker.csv (every frame: features, the
/// front-end's counts, failure, data fault) and estimator_metrics.csv (every estimated frame).
/// Rows go into <name>.part as they come (a run streams them: its memory does not grow with its
/// length); finish() renames the files into place.

#include <cstdio>
#include <filesystem>

#include "dlvins/pipeline/runner.h"

namespace dlvins::pipeline {

class FrameLogWriter {
 public:
  /// Opens both files in `dir` (which must exist) and writes their headers. InputError naming
  /// the file when it cannot be written.
  explicit FrameLogWriter(const std::filesystem::path& dir);
  /// Closes the files; without finish() they stay as <name>.part.
  ~FrameLogWriter();
  FrameLogWriter(const FrameLogWriter&) = delete;
  FrameLogWriter& operator=(const FrameLogWriter&) = delete;

  void append(const FrameLog& f);
  /// Flushes, closes and renames feature_tracker.csv.part and estimator_metrics.csv.part.
  void finish();

 private:
  std::filesystem::path dir_;
  std::FILE* features_ = nullptr;
  std::FILE* metrics_ = nullptr;
};

}  // namespace dlvins::pipeline
