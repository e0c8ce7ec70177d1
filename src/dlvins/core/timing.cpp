#include "dlvins/core/timing.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace dlvins {

double percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double rank = std::clamp(q, 0.0, 100.0) / 100.0 * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  const double frac = rank - static_cast<double>(lo);
  return values[lo] + frac * (values[hi] - values[lo]);
}

void TimingRecorder::record(const std::string& stage, double milliseconds) {
  std::lock_guard lock(mutex_);
  samples_[stage].push_back(milliseconds);
}

namespace {
TimingStats summarize(const std::vector<double>& v) {
  TimingStats s;
  if (v.empty()) return s;
  s.count = v.size();
  s.total_ms = std::accumulate(v.begin(), v.end(), 0.0);
  s.mean_ms = s.total_ms / static_cast<double>(v.size());
  s.median_ms = percentile(v, 50.0);
  s.p95_ms = percentile(v, 95.0);
  s.max_ms = *std::max_element(v.begin(), v.end());
  return s;
}
}  // namespace

TimingStats TimingRecorder::stats(const std::string& stage) const {
  std::lock_guard lock(mutex_);
  const auto it = samples_.find(stage);
  return it == samples_.end() ? TimingStats{} : summarize(it->second);
}

std::map<std::string, TimingStats> TimingRecorder::allStats() const {
  std::lock_guard lock(mutex_);
  std::map<std::string, TimingStats> out;
  for (const auto& [name, v] : samples_) out[name] = summarize(v);
  return out;
}

std::vector<double> TimingRecorder::samples(const std::string& stage) const {
  std::lock_guard lock(mutex_);
  const auto it = samples_.find(stage);
  return it == samples_.end() ? std::vector<double>{} : it->second;
}

void TimingRecorder::clear() {
  std::lock_guard lock(mutex_);
  samples_.clear();
}

ScopedTimer::ScopedTimer(TimingRecorder& recorder, std::string stage)
    : recorder_(&recorder), stage_(std::move(stage)), start_(std::chrono::steady_clock::now()) {}

ScopedTimer::~ScopedTimer() { stop(); }

double ScopedTimer::stop() {
  if (stopped_) return 0.0;
  stopped_ = true;
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  recorder_->record(stage_, ms);
  return ms;
}

}  // namespace dlvins
