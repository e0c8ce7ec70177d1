// Monocular SfM against exact geometry: the 5-point relative pose and the window structure
// recovered up to one similarity from noisy projections of known points seen by known cameras.
#include "dlvins/init/mono_sfm.h"

#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/so3.h"

namespace dlvins::init {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

/// A camera path looking along +z at points 3-8 m away, with rotation wobble.
std::vector<SE3> cameraPath(int frames, double step_m) {
  std::vector<SE3> T_W_C;
  for (int k = 0; k < frames; ++k) {
    const double s = k;
    const Eigen::Vector3d w(0.02 * std::sin(0.7 * s), 0.03 * std::cos(0.5 * s), 0.01 * s);
    T_W_C.emplace_back(so3::expQuat(w), Eigen::Vector3d(step_m * s, 0.3 * step_m * std::sin(s), 0.05 * step_m * s));
  }
  return T_W_C;
}

std::vector<Eigen::Vector3d> scene(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> xy(-3.0, 3.0), z(3.0, 8.0);
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k < n; ++k) p.emplace_back(xy(rng), xy(rng), z(rng));
  return p;
}

std::vector<SfmTrack> observe(const std::vector<SE3>& T_W_C, const std::vector<Eigen::Vector3d>& points, double sigma_px,
                              std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, sigma_px / 460.0);
  std::vector<SfmTrack> tracks;
  for (std::size_t i = 0; i < points.size(); ++i) {
    SfmTrack t;
    t.id = i;
    for (std::size_t k = 0; k < T_W_C.size(); ++k) {
      const Eigen::Vector3d pc = T_W_C[k].inverse() * points[i];
      const Eigen::Vector2d x = pc.head<2>() / pc.z();
      if (pc.z() < 0.5 || x.cwiseAbs().maxCoeff() > 0.8) continue;
      t.observations.emplace_back(static_cast<int>(k), x + Eigen::Vector2d(noise(rng), noise(rng)));
    }
    if (t.observations.size() >= 2) tracks.push_back(std::move(t));
  }
  return tracks;
}

TEST(MonoSfm, FivePointRelativePoseMatchesTheTruth) {
  std::mt19937 rng(4);
  const auto T_W_C = cameraPath(2, 0.4);
  const auto points = scene(150, rng);
  std::vector<Eigen::Vector2d> a, b;
  std::normal_distribution<double> noise(0.0, 0.5 / 460.0);
  for (const auto& p : points) {
    const Eigen::Vector3d pa = T_W_C[0].inverse() * p, pb = T_W_C[1].inverse() * p;
    a.push_back(pa.head<2>() / pa.z() + Eigen::Vector2d(noise(rng), noise(rng)));
    b.push_back(pb.head<2>() / pb.z() + Eigen::Vector2d(noise(rng), noise(rng)));
  }
  // 10 % gross outliers must be rejected by RANSAC.
  std::uniform_real_distribution<double> any(-0.5, 0.5);
  for (std::size_t k = 0; k < 15; ++k) b[k] = Eigen::Vector2d(any(rng), any(rng));
  int inliers = 0;
  SfmOptions o;
  o.ransac_threshold_px = 1.0;  // the noise here is 0.5 px per point
  const auto T = relativePoseFivePoint(a, b, o, &inliers);
  ASSERT_TRUE(T);
  const SE3 truth = T_W_C[0].inverse() * T_W_C[1];
  // RANSAC keeps the best minimal-sample model (no refinement): a few tenths of a degree with
  // 0.5 px noise; a wrong convention (inverse pose, swapped images) is off by degrees.
  EXPECT_LT(so3::angle(truth.quaternion().conjugate() * T->quaternion()) * kDeg, 0.5);
  const double dir = std::acos(std::clamp(truth.translation().normalized().dot(T->translation()), -1.0, 1.0)) * kDeg;
  EXPECT_LT(dir, 3.0);
  EXPECT_NEAR(T->translation().norm(), 1.0, 1e-9);
  EXPECT_GE(inliers, 110);
  EXPECT_LE(inliers, 140);
}

TEST(MonoSfm, WindowStructureEqualsTheTruthUpToOneSimilarity) {
  std::mt19937 rng(7);
  const auto T_W_C = cameraPath(11, 0.08);
  const auto tracks = observe(T_W_C, scene(200, rng), 0.5, rng);
  const auto r = solveMonoSfm(tracks, 11);
  ASSERT_TRUE(r);
  EXPECT_LT(r->rms_px, 1.0);
  ASSERT_EQ(r->T_r_C.size(), 11u);
  const int l = r->reference_frame;
  EXPECT_TRUE(r->T_r_C[static_cast<std::size_t>(l)].translation().isZero(1e-12));
  // Truth in the frame of camera l, scaled so that |p_l_n| matches the estimate.
  const SE3 T_l_W = T_W_C[static_cast<std::size_t>(l)].inverse();
  const double scale = r->T_r_C.back().translation().norm() / (T_l_W * T_W_C.back()).translation().norm();
  double max_rot = 0.0, max_pos = 0.0;
  for (std::size_t k = 0; k < 11; ++k) {
    const SE3 truth = T_l_W * T_W_C[k];
    max_rot = std::max(max_rot, so3::angle(truth.quaternion().conjugate() * r->T_r_C[k].quaternion()) * kDeg);
    max_pos = std::max(max_pos, (scale * truth.translation() - r->T_r_C[k].translation()).norm());
  }
  const double span = r->T_r_C.back().translation().norm();
  EXPECT_LT(max_rot, 0.5);  // 0.23 deg measured: the optimum for this noise and a 0.8 m path
  EXPECT_LT(max_pos, 0.02 * span) << "positions agree within 2 % of the l-n baseline";
  EXPECT_GT(r->points_r.size(), 150u);
}

TEST(MonoSfm, NoParallaxNoStructure) {
  // Pure rotation: no frame has the translation parallax that fixes a structure.
  std::mt19937 rng(9);
  std::vector<SE3> T_W_C;
  for (int k = 0; k < 11; ++k) T_W_C.emplace_back(so3::expQuat(Eigen::Vector3d(0.0, 0.012 * k, 0.0)), Eigen::Vector3d::Zero());
  const auto tracks = observe(T_W_C, scene(200, rng), 0.3, rng);
  EXPECT_FALSE(solveMonoSfm(tracks, 11));
}

}  // namespace
}  // namespace dlvins::init
