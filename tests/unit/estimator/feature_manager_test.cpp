// Landmark bookkeeping against a synthetic scene with exact geometry.
#include "dlvins/estimator/feature_manager.h"

#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/so3.h"

namespace dlvins::estimator {
namespace {

struct Scene {
  std::vector<Eigen::Vector3d> points;
  SE3 T_C0_C1 = SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.11, 0.0, 0.0));
};

Scene makeScene() {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  Scene s;
  for (int i = 0; i < 300; ++i) s.points.emplace_back(u(rng), u(rng), 6.0 + u(rng));
  return s;
}

/// Camera moving along x, `step` metres per frame.
SE3 cameraPose(int k, double step) {
  return SE3(so3::expQuat(Eigen::Vector3d(0.0, 0.01 * k, 0.0)), Eigen::Vector3d(step * k, 0.0, 0.0));
}

frontend::FeatureFrame observe(const Scene& s, const SE3& T_W_C0, bool stereo) {
  frontend::FeatureFrame f;
  f.cameras.resize(stereo ? 2 : 1);
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    for (std::size_t c = 0; c < f.cameras.size(); ++c) {
      const SE3 T = c == 0 ? T_W_C0 : T_W_C0 * s.T_C0_C1;
      const Eigen::Vector3d p = T.inverse() * s.points[i];
      if (p.z() < 0.5 || std::abs(p.x() / p.z()) > 0.8 || std::abs(p.y() / p.z()) > 0.5) continue;
      auto& cam = f.cameras[c];
      cam.ids.push_back(i);
      cam.normalized.emplace_back(p.x() / p.z(), p.y() / p.z());
      cam.velocities.emplace_back(Eigen::Vector2d::Zero());
      cam.bearings.push_back(p.normalized());
    }
  }
  return f;
}

TEST(Triangulation, DltRecoversThePoint) {
  const Eigen::Vector3d p(0.3, -0.2, 5.0);
  const SE3 a = cameraPose(0, 0.2), b = cameraPose(3, 0.2), c = cameraPose(6, 0.2);
  std::vector<Eigen::Vector3d> obs;
  for (const SE3& T : {a, b, c}) {
    const Eigen::Vector3d q = T.inverse() * p;
    obs.push_back(q / q.z());
  }
  const auto x = triangulateDlt({a, b, c}, obs);
  ASSERT_TRUE(x.has_value());
  EXPECT_LT((*x - p).norm(), 1e-9);
  // Diverging rays meet behind the cameras: rejected.
  const SE3 left(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero());
  const SE3 right(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1.0, 0.0, 0.0));
  EXPECT_FALSE(triangulateDlt({left, right}, {Eigen::Vector3d(-0.1, 0, 1), Eigen::Vector3d(0.1, 0, 1)}).has_value());
}

TEST(FeatureManager, KeyframesByParallaxAndStereoDepths) {
  const Scene s = makeScene();
  FeatureManager fm;
  // Slow motion: 1 cm per frame, ~1 px parallax -> not keyframes; fast: 10 cm -> keyframes.
  std::vector<SE3> poses;
  for (int k = 0; k < 4; ++k) {
    poses.push_back(cameraPose(k, 0.01));
    const bool keyframe = fm.addFrame(k, observe(s, poses.back(), true), 0.0);
    if (k >= 2) {
      EXPECT_FALSE(keyframe) << "parallax " << fm.lastParallaxPx();
    }
  }
  FeatureManager fast;
  for (int k = 0; k < 4; ++k) {
    const bool keyframe = fast.addFrame(k, observe(s, cameraPose(k, 0.1), true), 0.0);
    EXPECT_TRUE(keyframe) << "parallax " << fast.lastParallaxPx();
  }
  // Stereo triangulation in the first frame gives the exact depths.
  fm.triangulate(poses, s.T_C0_C1);
  int checked = 0;
  for (const auto& [id, l] : fm.landmarks()) {
    if (!l.observations.front().stereo) continue;
    ASSERT_GT(l.inverse_depth, 0.0) << id;
    const double depth = (poses[static_cast<std::size_t>(l.start_frame)].inverse() * s.points[id]).z();
    EXPECT_NEAR(1.0 / l.inverse_depth, depth, 1e-6 * depth);
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

TEST(FeatureManager, MonoTriangulationAndReanchoringKeepThePoints) {
  const Scene s = makeScene();
  FeatureManager fm;
  std::vector<SE3> poses;
  for (int k = 0; k < 6; ++k) {
    poses.push_back(cameraPose(k, 0.1));
    fm.addFrame(k, observe(s, poses.back(), false), 0.0);
  }
  fm.triangulate(poses, s.T_C0_C1);
  std::map<std::uint64_t, Eigen::Vector3d> before;
  for (const auto& [id, l] : fm.landmarks()) {
    if (l.inverse_depth <= 0.0) continue;
    const Eigen::Vector3d p = poses[static_cast<std::size_t>(l.start_frame)] *
                              (l.observations.front().cam0.point / l.inverse_depth);
    EXPECT_LT((p - s.points[id]).norm(), 1e-6);
    before[id] = p;
  }
  ASSERT_GT(before.size(), 100u);
  fm.removeOldest(poses[0], poses[1]);
  poses.erase(poses.begin());
  for (const auto& [id, l] : fm.landmarks()) {
    const auto it = before.find(id);
    if (it == before.end() || l.inverse_depth <= 0.0) continue;
    const Eigen::Vector3d p = poses[static_cast<std::size_t>(l.start_frame)] *
                              (l.observations.front().cam0.point / l.inverse_depth);
    EXPECT_LT((p - it->second).norm(), 1e-6) << "re-anchored in the next frame";
    EXPECT_GE(l.start_frame, 0);
  }
}

TEST(FeatureManager, RemovingTheSecondNewestKeepsObservationsContiguous) {
  const Scene s = makeScene();
  FeatureManager fm;
  for (int k = 0; k < 5; ++k) fm.addFrame(k, observe(s, cameraPose(k, 0.05), false), 0.0);
  std::size_t seen_in_all = 0;
  for (const auto& [id, l] : fm.landmarks()) seen_in_all += l.start_frame == 0 && l.endFrame() == 4;
  fm.removeSecondNewest(4);
  std::size_t after = 0;
  for (const auto& [id, l] : fm.landmarks()) {
    EXPECT_LE(l.endFrame(), 3);
    after += l.start_frame == 0 && l.endFrame() == 3;
  }
  EXPECT_EQ(after, seen_in_all);
  fm.remove({fm.landmarks().begin()->first});
  EXPECT_GT(fm.usableCount(2), 50u);
}

}  // namespace
}  // namespace dlvins::estimator
