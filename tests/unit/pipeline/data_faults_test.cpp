// The IMU guard's verdicts, one per kind of fault, against samples whose fault is known.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "dlvins/pipeline/data_faults.h"

namespace {

using dlvins::ImuSample;
using dlvins::Timestamp;
using dlvins::pipeline::FaultAction;
using dlvins::pipeline::FaultKind;
using dlvins::pipeline::FaultOptions;
using dlvins::pipeline::ImuGuard;
using Verdict = ImuGuard::Verdict;

ImuSample sample(Timestamp t_ns, double ax = 0.1) {
  ImuSample s;
  s.t_ns = t_ns;
  s.acc = {ax, 0.2, 9.81};
  s.gyr = {0.01, -0.02, 0.03};
  return s;
}

constexpr Timestamp kMs = 1'000'000;

TEST(ImuGuard, AcceptsARegularStreamAndDropsWhatCannotBeIntegrated) {
  ImuGuard guard{FaultOptions{}};
  EXPECT_EQ(guard.check(sample(0)), Verdict::Accept);
  EXPECT_EQ(guard.check(sample(5 * kMs)), Verdict::Accept);
  // A duplicate, a sample from the past, an impossible value and a non-finite one: each dropped,
  // the last accepted stamp unchanged.
  EXPECT_EQ(guard.check(sample(5 * kMs)), Verdict::Drop);
  EXPECT_EQ(guard.fault().kind, FaultKind::ImuDuplicate);
  EXPECT_EQ(guard.check(sample(3 * kMs)), Verdict::Drop);
  EXPECT_EQ(guard.fault().kind, FaultKind::ImuOutOfOrder);
  EXPECT_EQ(guard.check(sample(10 * kMs, 200.0)), Verdict::Drop);
  EXPECT_EQ(guard.fault().kind, FaultKind::ImuOutOfRange);
  EXPECT_EQ(guard.fault().action, FaultAction::Dropped);
  EXPECT_EQ(guard.check(sample(10 * kMs, std::numeric_limits<double>::quiet_NaN())), Verdict::Drop);
  EXPECT_EQ(guard.check(sample(10 * kMs, 1e30)), Verdict::Drop);
  ASSERT_TRUE(guard.last().has_value());
  EXPECT_EQ(*guard.last(), 5 * kMs);
  // The sample after them is a regular one (10 ms after the last accepted one: no gap).
  EXPECT_EQ(guard.check(sample(10 * kMs)), Verdict::Accept);
  // Within the range: 15 g is a hard landing, not a fault.
  EXPECT_EQ(guard.check(sample(15 * kMs, 15 * 9.81)), Verdict::Accept);
}

TEST(ImuGuard, AGapOrAClockJumpRestartsOrStopsByItsPolicy) {
  FaultOptions o;
  ImuGuard guard{o};
  ASSERT_EQ(guard.check(sample(0)), Verdict::Accept);
  // 3 s without samples: a gap, by default a restart from this sample on.
  EXPECT_EQ(guard.check(sample(3000 * kMs)), Verdict::Restart);
  EXPECT_EQ(guard.fault().kind, FaultKind::ImuGap);
  EXPECT_EQ(guard.fault().action, FaultAction::Restarted);
  EXPECT_EQ(*guard.last(), 3000 * kMs);
  EXPECT_EQ(guard.check(sample(3005 * kMs)), Verdict::Accept);
  // Just within the limit is no gap; just beyond it is.
  EXPECT_EQ(guard.check(sample(3104 * kMs)), Verdict::Accept);
  EXPECT_EQ(guard.check(sample(3206 * kMs)), Verdict::Restart);
  // An hour forward, or back: a clock jump, by default a stop.
  EXPECT_EQ(guard.check(sample(3206 * kMs + 3600'000 * kMs)), Verdict::Stop);
  EXPECT_EQ(guard.fault().kind, FaultKind::ImuClockJump);
  EXPECT_EQ(guard.fault().action, FaultAction::Stopped);
  EXPECT_EQ(guard.check(sample(3206 * kMs - 20'000 * kMs)), Verdict::Stop);
  EXPECT_EQ(guard.fault().kind, FaultKind::ImuClockJump);

  o.imu_gap = "stop";
  o.imu_clock_jump = "restart";
  o.imu_out_of_order = "stop";
  o.imu_out_of_range = "stop";
  ImuGuard strict{o};
  ASSERT_EQ(strict.check(sample(0)), Verdict::Accept);
  EXPECT_EQ(strict.check(sample(500 * kMs)), Verdict::Stop);
  EXPECT_EQ(strict.check(sample(3600'000 * kMs)), Verdict::Restart);
  EXPECT_EQ(strict.check(sample(3600'000 * kMs)), Verdict::Stop);
  EXPECT_EQ(strict.check(sample(3600'005 * kMs, -1e9)), Verdict::Stop);
  EXPECT_EQ(strict.fault().kind, FaultKind::ImuOutOfRange);
}

TEST(ImuGuard, LimitsComeFromTheOptions) {
  FaultOptions o;
  o.imu_max_gap_s = 0.01;
  o.accel_max_mps2 = 20.0;
  o.gyro_max_radps = 1.0;
  ImuGuard guard{o};
  ASSERT_EQ(guard.check(sample(0)), Verdict::Accept);
  EXPECT_EQ(guard.check(sample(20 * kMs)), Verdict::Restart);
  EXPECT_EQ(guard.check(sample(25 * kMs, 25.0)), Verdict::Drop);
  ImuSample spin = sample(25 * kMs);
  spin.gyr.z() = -1.5;
  EXPECT_EQ(guard.check(spin), Verdict::Drop);
  EXPECT_NE(guard.fault().detail.find("-1.5"), std::string::npos) << guard.fault().detail;
}

}  // namespace
