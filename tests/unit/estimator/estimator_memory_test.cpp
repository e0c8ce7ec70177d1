// Bounded memory (issue 21): over a long feature-level simulation the estimator's heap and its
// containers stay flat. The heap is glibc's own count of bytes in use (mallinfo2), independent of
// anything the estimator reports; this executable does not link jemalloc.
#include <malloc.h>

#include <algorithm>
#include <cstddef>

#include <gtest/gtest.h>

#include "dlvins/estimator/estimator.h"
#include "support/feature_sim.h"

namespace dlvins::estimator {
namespace {

/// Bytes the process has allocated and not freed (small chunks + mmapped ones).
std::size_t heapInUse() {
  const struct mallinfo2 m = mallinfo2();
  return m.uordblks + m.hblkhd;
}

TEST(EstimatorMemory, HeapAndContainersStayFlatOverALongRun) {
  testing::FeatureSimOptions so;
  so.duration_s = 40.0;  // 800 frames; before the fix the heap grew by ~0.2-0.5 MB per frame
  so.attach_covariances = false;
  testing::FeatureSimulation sim(so);
  EstimatorOptions o;
  o.max_solver_time_s = 0.0;  // repeatable
  Estimator est(sim.cameras(), ImuNoise{}, o);
  const auto times = sim.frameTimes();
  ASSERT_GT(times.size(), 700u);
  const std::size_t mark = 200;  // 10 s in: the window is full and the prior exists
  std::size_t heap_at_mark = 0, heap_max = 0, states = 0;
  EstimatorFootprint largest;
  Timestamp fed = 0;
  for (std::size_t k = 0; k < times.size(); ++k) {
    for (const auto& m : sim.imu(fed, times[k])) est.addImu(m);
    fed = times[k];
    states += est.addFrame(sim.track(times[k], k)).has_value();
    const EstimatorFootprint f = est.footprint();
    largest.window_frames = std::max(largest.window_frames, f.window_frames);
    largest.landmarks = std::max(largest.landmarks, f.landmarks);
    largest.observations = std::max(largest.observations, f.observations);
    largest.imu_buffered = std::max(largest.imu_buffered, f.imu_buffered);
    largest.preintegrated_samples = std::max(largest.preintegrated_samples, f.preintegrated_samples);
    largest.prior_blocks = std::max(largest.prior_blocks, f.prior_blocks);
    largest.prior_terms = std::max(largest.prior_terms, f.prior_terms);
    largest.events = std::max(largest.events, f.events);
    if (k == mark) heap_at_mark = heapInUse();
    if (k > mark) heap_max = std::max(heap_max, heapInUse());
  }
  // It tracked the whole run (a reset would also empty the window and hide growth).
  ASSERT_EQ(est.resets(), 0) << est.lastFailure();
  EXPECT_GT(states, times.size() - 50);
  ASSERT_GT(heap_at_mark, 0u);
  // 600 frames after the mark: a few MB at most for allocator slack and container capacity.
  const double growth_mb = (static_cast<double>(heap_max) - static_cast<double>(heap_at_mark)) / (1024.0 * 1024.0);
  EXPECT_LT(growth_mb, 4.0) << "heap at frame " << mark << ": " << heap_at_mark / 1024 << " KiB, largest after: "
                            << heap_max / 1024 << " KiB";
  // The containers, against bounds from the options and the simulation (150 tracks at most).
  const std::size_t window = static_cast<std::size_t>(o.window_size) + 1;
  EXPECT_LE(largest.window_frames, window);
  EXPECT_LE(largest.landmarks, 150 * window);
  EXPECT_LE(largest.observations, 150 * window);
  // 200 Hz IMU, keyframes at least every max_keyframe_interval_s (0.5 s): ~100 samples per
  // interval, window intervals in all (1.5x slack for the interval that is still open).
  EXPECT_LE(largest.preintegrated_samples, window * 150);
  EXPECT_LE(largest.imu_buffered, 20u);  // one frame's worth (10 at 20 Hz) and the carried sample
  EXPECT_GT(largest.prior_blocks, 0u);
  EXPECT_LE(largest.prior_blocks, 2 * window + 3);  // pose + speed-bias per frame, extrinsics, td
  EXPECT_EQ(largest.prior_terms, 0u);
  EXPECT_EQ(largest.events, 0u);  // events are off
}

}  // namespace
}  // namespace dlvins::estimator
