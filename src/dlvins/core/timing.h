#pragma once
/// \file
/// Per-stage wall-clock timing: the pipeline records each stage's duration per frame and reports
/// count / mean / p95 / max in summaries.

#include <chrono>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace dlvins {

/// Summary of one stage's durations, in milliseconds.
struct TimingStats {
  std::size_t count = 0;
  double mean_ms = 0.0;
  double median_ms = 0.0;
  double p95_ms = 0.0;
  double max_ms = 0.0;
  double total_ms = 0.0;
};

/// Collects durations by stage name. Thread-safe: stages on different threads may record at once.
class TimingRecorder {
 public:
  void record(const std::string& stage, double milliseconds);
  /// Stats of one stage (all zero when it never ran).
  TimingStats stats(const std::string& stage) const;
  /// Stats of every stage, sorted by name.
  std::map<std::string, TimingStats> allStats() const;
  /// Raw samples of one stage in recording order.
  std::vector<double> samples(const std::string& stage) const;
  void clear();

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::vector<double>> samples_;
};

/// Records the time from construction to destruction (or to stop()) under `stage`.
class ScopedTimer {
 public:
  ScopedTimer(TimingRecorder& recorder, std::string stage);
  ~ScopedTimer();
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;
  /// Records now and returns the elapsed milliseconds; later calls and the destructor do nothing.
  double stop();

 private:
  TimingRecorder* recorder_;
  std::string stage_;
  std::chrono::steady_clock::time_point start_;
  bool stopped_ = false;
};

/// Percentile with linear interpolation between order statistics (numpy's default), q in [0, 100].
double percentile(std::vector<double> values, double q);

}  // namespace dlvins
