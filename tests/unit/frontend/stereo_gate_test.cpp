// Stereo gate on the real EuRoC cam0/cam1 calibration (or, without ../shared, a synthetic
// pinhole-radtan rig of the same shape): known 3-D points projected through both cameras give the
// truth for each verdict.
#include "dlvins/frontend/verify/stereo_gate.h"

#include <chrono>
#include <iostream>
#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "support/euroc_stereo.h"
#include "support/test_paths.h"

namespace dlvins::frontend {
namespace {

namespace t = dlvins::testing;

struct Rig {
  camera::CameraCalibration cam0, cam1;
  SE3 T_C1_C0;
  std::string source;
};

/// EuRoC-like: 752x480 radtan, 11 cm baseline along x, a slight relative rotation.
Rig syntheticRig() {
  Rig r;
  r.cam0.model =
      camera::makeCameraModel("pinhole-radtan", 752, 480, {458.7, 457.3, 367.2, 248.4, -0.28, 0.07, 2e-4, 2e-5});
  r.cam1.model =
      camera::makeCameraModel("pinhole-radtan", 752, 480, {457.6, 456.1, 379.9, 255.2, -0.28, 0.07, -1e-4, -2e-5});
  r.cam0.T_B_C = SE3(so3::exp(Eigen::Vector3d(0.01, -0.02, 1.55)), Eigen::Vector3d(-0.02, -0.06, 0.01));
  r.cam1.T_B_C =
      r.cam0.T_B_C * SE3(so3::exp(Eigen::Vector3d(0.004, -0.002, 0.001)), Eigen::Vector3d(0.11, 0.0, 0.0005));
  r.T_C1_C0 = r.cam1.T_B_C.inverse() * r.cam0.T_B_C;
  r.source = "synthetic rig";
  return r;
}

bool haveEuroc() { return !t::sharedDir().empty() && std::filesystem::exists(t::eurocClipMav0() / "cam1/sensor.yaml"); }

Rig eurocRig() {
  Rig r;
  const t::EurocStereo s = t::loadEurocStereo();
  r.cam0 = s.cam0;
  r.cam1 = s.cam1;
  r.T_C1_C0 = r.cam1.T_B_C.inverse() * r.cam0.T_B_C;
  r.source = "EuRoC MH_01 calibration";
  return r;
}

/// The real calibration when ../shared has it, else the synthetic rig.
Rig rig() { return haveEuroc() ? eurocRig() : syntheticRig(); }

struct Pair {
  Eigen::Vector2d px0, px1;
};

/// Points in cam0 at depths [z_min, z_max] that both cameras see, 10 px inside the image.
std::vector<Pair> visiblePairs(const Rig& r, double z_min, double z_max, int n, unsigned seed,
                               std::vector<Eigen::Vector3d>* points = nullptr) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Pair> out;
  while (static_cast<int>(out.size()) < n) {
    const Eigen::Vector2d px0(10 + u(rng) * (r.cam0.model->width() - 20), 10 + u(rng) * (r.cam0.model->height() - 20));
    Eigen::Vector3d f;
    if (!r.cam0.model->unproject(px0, f)) continue;
    const double z = z_min + u(rng) * (z_max - z_min);
    const Eigen::Vector3d p = f / f.z() * z;
    Eigen::Vector2d px1;
    if (!r.cam1.model->project(r.T_C1_C0 * p, px1) || !r.cam1.model->inImage(px1, 10.0)) continue;
    Eigen::Vector2d px0_back;
    r.cam0.model->project(p, px0_back);
    out.push_back({px0_back, px1});
    if (points) points->push_back(p);
  }
  return out;
}

void checkVerdicts(const Rig& r) {
  std::cout << "[stereo_gate] rig: " << r.source << "\n";
  const StereoGate gate(r.cam0, r.cam1, StereoGateOptions{});

  // 1. Exact projections of points 0.5-40 m ahead: all kept.
  std::vector<Eigen::Vector3d> points;
  const std::vector<Pair> kept = visiblePairs(r, 0.5, 40.0, 500, 1, &points);
  int n_kept = 0;
  for (const Pair& p : kept) n_kept += gate.check(p.px0, p.px1) == StereoVerdict::Kept;
  EXPECT_EQ(n_kept, 500);

  // 2. Points at infinity (cam1 sees the direction rotated, not shifted): no disparity.
  int n_inf = 0, n_inf_total = 0;
  for (const Eigen::Vector3d& p : points) {
    Eigen::Vector2d px0, px1;
    if (!r.cam0.model->project(p, px0) || !r.cam1.model->project(r.T_C1_C0.rotation() * p, px1)) continue;
    ++n_inf_total;
    n_inf += gate.check(px0, px1) == StereoVerdict::NoDisparity;
  }
  EXPECT_GT(n_inf_total, 400);
  EXPECT_EQ(n_inf, n_inf_total);

  // 3. Behind: cam1's pixel mirrored about the point at infinity (the rays diverge); and too far:
  //    15-30 m with max_depth_m = 10 (the disparity is still 1.7-3.4 px).
  int n_behind = 0, n_behind_total = 0;
  for (const Eigen::Vector3d& p : points) {
    Eigen::Vector2d px0, px1, inf1;
    r.cam0.model->project(p, px0);
    r.cam1.model->project(r.T_C1_C0 * p, px1);
    r.cam1.model->project(r.T_C1_C0.rotation() * p, inf1);
    if ((px1 - inf1).norm() < 2.0) continue;  // nearly at infinity already
    ++n_behind_total;
    n_behind += gate.check(px0, inf1 + (inf1 - px1)) == StereoVerdict::Depth;
  }
  EXPECT_GT(n_behind_total, 200);  // 250 of the 500 (depth below ~25 m)
  EXPECT_EQ(n_behind, n_behind_total);
  StereoGateOptions near_only;
  near_only.max_depth_m = 10.0;
  const StereoGate near_gate(r.cam0, r.cam1, near_only);
  int n_far = 0;
  for (const Pair& p : visiblePairs(r, 15.0, 30.0, 200, 2))
    n_far += near_gate.check(p.px0, p.px1) == StereoVerdict::Depth;
  EXPECT_EQ(n_far, 200);

  // 4. px1 moved 3 px across its epipolar line (vertically: the EuRoC baseline is along x). The
  //    triangulation splits the error, about 1.5 px per view, the default bound itself: rejected
  //    with max_reprojection_px 1.0; with the default, 4 px are rejected. Along the line a shift
  //    is a depth change (kept or Depth, never Reprojection).
  StereoGateOptions tight;
  tight.max_reprojection_px = 1.0;
  const StereoGate tight_gate(r.cam0, r.cam1, tight);
  int n3 = 0, n3_default = 0, n4 = 0, along_reproj = 0;
  const std::vector<Pair> near = visiblePairs(r, 1.0, 10.0, 300, 3);
  for (const Pair& p : near) {
    n3 += tight_gate.check(p.px0, p.px1 + Eigen::Vector2d(0, 3)) == StereoVerdict::Reprojection;
    n3_default += gate.check(p.px0, p.px1 + Eigen::Vector2d(0, 3)) == StereoVerdict::Reprojection;
    n4 += gate.check(p.px0, p.px1 - Eigen::Vector2d(0, 4)) == StereoVerdict::Reprojection;
    along_reproj += gate.check(p.px0, p.px1 + Eigen::Vector2d(3, 0)) == StereoVerdict::Reprojection;
  }
  std::cout << "[stereo_gate] 3 px across the line rejected: " << n3 << "/300 (bound 1.0 px), " << n3_default
            << "/300 (default 1.5 px); 4 px: " << n4 << "/300; 3 px along the line as Reprojection: " << along_reproj
            << "/300\n";
  EXPECT_EQ(n3, 300);
  EXPECT_EQ(n4, 300);
  EXPECT_LE(along_reproj, 3);
}

TEST(StereoGate, EurocCalibrationKeepsProjectedPointsAndRejectsEachFailureForItsReason) {
  if (!haveEuroc()) GTEST_SKIP() << "../shared/data/euroc_MH_01_easy_clip not found; the synthetic rig test still runs";
  checkVerdicts(eurocRig());
}

TEST(StereoGate, SyntheticRigKeepsProjectedPointsAndRejectsEachFailureForItsReason) { checkVerdicts(syntheticRig()); }

TEST(StereoGate, TimingOn256Pairs) {
  const Rig r = rig();
  const StereoGate gate(r.cam0, r.cam1, StereoGateOptions{});
  const std::vector<Pair> pairs = visiblePairs(r, 0.5, 40.0, 256, 5);
  constexpr int kRounds = 200;
  int kept = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kRounds; ++i)
    for (const Pair& p : pairs) kept += gate.check(p.px0, p.px1) == StereoVerdict::Kept;
  const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / kRounds;
  EXPECT_EQ(kept, 256 * kRounds);
  std::cout << "[stereo_gate] " << us << " us per 256 pairs (" << us / 256.0 << " us per pair)\n";
}

TEST(StereoGate, BadOptionsAreInputErrors) {
  const Rig r = rig();
  StereoGateOptions o;
  o.max_depth_m = 0.05;  // below min_depth_m
  EXPECT_THROW(StereoGate(r.cam0, r.cam1, o), InputError);
  o = {};
  o.max_reprojection_px = 0.0;
  EXPECT_THROW(StereoGate(r.cam0, r.cam1, o), InputError);
  EXPECT_STREQ(toString(StereoVerdict::NoDisparity), "no_disparity");
}

}  // namespace
}  // namespace dlvins::frontend
