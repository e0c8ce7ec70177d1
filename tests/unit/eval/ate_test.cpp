#include "dlvins/eval/ate.h"

#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/so3.h"
#include "dlvins/eval/synthetic_trajectory.h"

namespace dlvins::eval {
namespace {

/// evo's nearest_time association written out literally: linear scan, argmin, first on ties.
Association evoLiteral(const io::Trajectory& gt, const io::Trajectory& est, double max_diff, double offset) {
  const bool second_longer = est.size() > gt.size();
  const io::Trajectory& shorter = second_longer ? gt : est;
  const io::Trajectory& longer = second_longer ? est : gt;
  const double off = second_longer ? offset : -offset;
  Association a;
  for (std::size_t i = 0; i < shorter.size(); ++i) {
    std::size_t arg = 0;
    double best = INFINITY;
    for (std::size_t j = 0; j < longer.size(); ++j) {
      const double d = std::abs((longer.seconds(j) + off) - shorter.seconds(i));
      if (d < best) {
        best = d;
        arg = j;
      }
    }
    if (best <= max_diff) {
      (second_longer ? a.gt_ids : a.est_ids).push_back(i);
      (second_longer ? a.est_ids : a.gt_ids).push_back(arg);
    }
  }
  return a;
}

io::Trajectory randomStamps(std::size_t n, unsigned seed, Timestamp step_ns, bool duplicates) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<Timestamp> jitter(0, step_ns);
  io::Trajectory t;
  Timestamp s = 1403636584763555584LL;
  for (std::size_t i = 0; i < n; ++i) {
    s += (duplicates && i % 7 == 3) ? 0 : jitter(rng) + 1;
    t.stamps.push_back(s);
    t.poses.emplace_back();
  }
  return t;
}

TEST(Association, MatchesEvoLiteralOnRandomStampsTiesAndOffsets) {
  for (unsigned seed = 0; seed < 30; ++seed) {
    const io::Trajectory gt = randomStamps(80 + seed, seed, 5'000'000, seed % 3 == 0);
    const io::Trajectory est = randomStamps(60 + 2 * seed, 100 + seed, 9'000'000, seed % 4 == 0);
    for (const double offset : {0.0, 0.0123, -0.05}) {
      for (const double max_diff : {0.001, 0.01, 0.1}) {
        const Association ours = associate(gt, est, {max_diff, offset});
        const Association evo = evoLiteral(gt, est, max_diff, offset);
        EXPECT_EQ(ours.gt_ids, evo.gt_ids) << seed << " " << offset << " " << max_diff;
        EXPECT_EQ(ours.est_ids, evo.est_ids) << seed << " " << offset << " " << max_diff;
      }
    }
  }
}

TEST(Association, GridStampsExactlyMaxDiffApartAreAssociatedAsInEvo) {
  // Stamps exactly 10 ms apart: the float comparison decides, in evo and in dlvins alike.
  io::Trajectory gt, est;
  for (int i = 0; i < 20; ++i) {
    gt.stamps.push_back(1403636584000000000LL + i * 5'000'000LL);
    gt.poses.emplace_back();
  }
  for (int i = 0; i < 5; ++i) {
    est.stamps.push_back(1403636584000000000LL + 100'000'000LL + i * 10'000'000LL);
    est.poses.emplace_back();
  }
  const Association a = associate(gt, est, {0.01, 0.0});
  const Association e = evoLiteral(gt, est, 0.01, 0.0);
  EXPECT_EQ(a.gt_ids, e.gt_ids);
  EXPECT_EQ(a.est_ids, e.est_ids);
}

TEST(Ate, PerfectEstimateInAnotherFrameHasZeroError) {
  const io::Trajectory gt = makeFigureEight(30.0, 200.0);
  EstimatePerturbation p;
  p.frame.R = so3::exp(Eigen::Vector3d(0.1, -0.2, 1.3));
  p.frame.t = Eigen::Vector3d(5, -3, 1);
  p.frame.scale = 0.5;
  p.position_noise_m = 0.0;
  p.drift_m_per_sqrt_s = 0.0;
  p.yaw_drift_rad_per_s = 0.0;
  const io::Trajectory est = perturbEstimate(gt, p);
  AteOptions o;
  o.align = AlignMode::Sim3;
  const AteResult r = computeAte(gt, est, o);
  EXPECT_EQ(r.pairs, est.size());
  EXPECT_LT(r.stats.max, 1e-9);
  EXPECT_NEAR(r.scale, 0.5, 1e-12);
  EXPECT_FALSE(r.failed);
  // SE3 cannot absorb the scale: a large error, flagged as failed by the 5 % rule.
  o.align = AlignMode::SE3;
  const AteResult se3 = computeAte(gt, est, o);
  EXPECT_GT(se3.stats.rmse, 0.05 * se3.gt_length_m);
  EXPECT_TRUE(se3.failed);
  EXPECT_NE(se3.failure_reason.find("exceeds 5%"), std::string::npos) << se3.failure_reason;
}

TEST(Ate, WhiteNoiseGivesItsExpectedRmse) {
  const io::Trajectory gt = makeFigureEight(60.0, 200.0);
  EstimatePerturbation p;
  p.position_noise_m = 0.02;
  p.drift_m_per_sqrt_s = 0.0;
  p.yaw_drift_rad_per_s = 0.0;
  const AteResult r = computeAte(gt, perturbEstimate(gt, p));
  // |n| for n ~ N(0, s^2 I3) has RMS s sqrt(3).
  EXPECT_NEAR(r.stats.rmse, 0.02 * std::sqrt(3.0), 0.0015);
  EXPECT_EQ(r.pairs, 1201u);
}

TEST(Ate, OffsetShiftsTheEstimateStamps) {
  const io::Trajectory gt = makeFigureEight(20.0, 200.0);
  EstimatePerturbation p;
  p.position_noise_m = 0.0;
  p.drift_m_per_sqrt_s = 0.0;
  p.yaw_drift_rad_per_s = 0.0;
  p.time_offset_s = 0.5;
  const io::Trajectory est = perturbEstimate(gt, p);
  AteOptions o;
  EXPECT_GT(computeAte(gt, est, o).stats.rmse, 0.0) << "stamps do not line up: errors";
  o.association.offset_s = -0.5;
  const AteResult r = computeAte(gt, est, o);
  EXPECT_LT(r.stats.max, 1e-9);
}

TEST(Ate, NAlignUsesOnlyTheFirstPoses) {
  const io::Trajectory gt = makeFigureEight(30.0, 200.0);
  EstimatePerturbation p;
  p.position_noise_m = 0.0;
  p.drift_m_per_sqrt_s = 0.0;
  p.yaw_drift_rad_per_s = 0.01;  // pure yaw drift: aligning on the start leaves the end off
  const io::Trajectory est = perturbEstimate(gt, p);
  AteOptions o;
  o.n_align = 10;
  const AteResult start = computeAte(gt, est, o);
  double head = 0.0;
  for (int i = 0; i < 10; ++i) head = std::max(head, start.errors[static_cast<std::size_t>(i)]);
  EXPECT_LT(head, 0.01);
  EXPECT_GT(start.stats.max, 0.3);  // 0.3 rad of yaw at up to 4 m from the origin
  o.n_align = 0;
  const AteResult all = computeAte(gt, est, o);
  EXPECT_LT(all.stats.max, start.stats.max);
  EXPECT_LT(all.stats.rmse, start.stats.rmse);
}

TEST(AteFailureRule, TooFewPairsNoOverlapAndNonFinite) {
  const io::Trajectory gt = makeFigureEight(10.0, 200.0);
  io::Trajectory est = gt.subset({0, 400, 800, 1200});
  AteResult r = computeAte(gt, est);
  EXPECT_TRUE(r.failed);
  EXPECT_EQ(r.pairs, 4u);
  EXPECT_NE(r.failure_reason.find("only 4 associated poses"), std::string::npos);

  io::Trajectory later = gt;
  for (auto& s : later.stamps) s += 100 * kNsPerSecond;
  later.stamps_s.clear();
  r = computeAte(gt, later);
  EXPECT_TRUE(r.failed);
  EXPECT_EQ(r.pairs, 0u);

  io::Trajectory nan = gt.subset({0, 100, 200, 300, 400, 500, 600});
  nan.poses[3].translation().x() = NAN;
  AteOptions none;
  none.align = AlignMode::None;
  r = computeAte(gt, nan, none);
  EXPECT_TRUE(r.failed);
  EXPECT_EQ(r.failure_reason, "non-finite position error");
}

TEST(Ate, GroundTruthLengthCoversTheAssociatedSpanOnly) {
  const io::Trajectory gt = makeFigureEight(40.0, 200.0);
  // Only the first 20 s are estimated: the length is the path of those 20 s.
  std::vector<std::size_t> ids;
  for (std::size_t i = 0; i <= 4000; i += 10) ids.push_back(i);
  const AteResult r = computeAte(gt, gt.subset(ids));
  const std::vector<std::size_t> first_half = [] {
    std::vector<std::size_t> v;
    for (std::size_t i = 0; i <= 4000; ++i) v.push_back(i);
    return v;
  }();
  EXPECT_NEAR(r.gt_length_m, gt.subset(first_half).pathLength(), 1e-9);
  EXPECT_NEAR(r.gt_length_m, 0.5 * gt.pathLength(), 0.01 * gt.pathLength());
}

}  // namespace
}  // namespace dlvins::eval
