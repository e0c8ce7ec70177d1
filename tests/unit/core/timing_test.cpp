#include "dlvins/core/timing.h"

#include <thread>

#include <gtest/gtest.h>

namespace dlvins {
namespace {

TEST(Timing, PercentileMatchesNumpyLinearInterpolation) {
  // numpy.percentile([1, 2, 3, 4], q) -> 1.0, 1.75, 2.5, 3.85, 4.0 for q = 0, 25, 50, 95, 100.
  const std::vector<double> v = {4, 1, 3, 2};
  EXPECT_DOUBLE_EQ(percentile(v, 0), 1.0);
  EXPECT_DOUBLE_EQ(percentile(v, 25), 1.75);
  EXPECT_DOUBLE_EQ(percentile(v, 50), 2.5);
  EXPECT_DOUBLE_EQ(percentile(v, 95), 3.85);
  EXPECT_DOUBLE_EQ(percentile(v, 100), 4.0);
  EXPECT_DOUBLE_EQ(percentile({}, 50), 0.0);
}

TEST(Timing, RecorderSummarizesPerStage) {
  TimingRecorder rec;
  for (int i = 1; i <= 20; ++i) rec.record("track", i);
  rec.record("solve", 7.0);
  const TimingStats s = rec.stats("track");
  EXPECT_EQ(s.count, 20u);
  EXPECT_DOUBLE_EQ(s.mean_ms, 10.5);
  EXPECT_DOUBLE_EQ(s.median_ms, 10.5);
  EXPECT_DOUBLE_EQ(s.p95_ms, 19.05);
  EXPECT_DOUBLE_EQ(s.max_ms, 20.0);
  EXPECT_EQ(rec.allStats().size(), 2u);
  EXPECT_EQ(rec.stats("missing").count, 0u);
}

TEST(Timing, ScopedTimerMeasuresWallTime) {
  TimingRecorder rec;
  {
    ScopedTimer t(rec, "sleep");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(rec.samples("sleep").size(), 1u);
  EXPECT_GE(rec.samples("sleep")[0], 19.0);
  ScopedTimer t2(rec, "once");
  t2.stop();
  t2.stop();
  EXPECT_EQ(rec.samples("once").size(), 1u);
}

TEST(Timing, RecorderIsThreadSafe) {
  TimingRecorder rec;
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k)
    threads.emplace_back([&rec] {
      for (int i = 0; i < 1000; ++i) rec.record("stage", 1.0);
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(rec.stats("stage").count, 4000u);
}

}  // namespace
}  // namespace dlvins
