// GFTT + LK front-end on the real EuRoC clip and on simulated frames with exact geometry.
#include "dlvins/frontend/track/lk_tracker.h"

#include <algorithm>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/core/timing.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/sim/sequence_writer.h"
#include "support/test_paths.h"

namespace dlvins::frontend {
namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;
using ::testing::HasSubstr;

/// Distance in pixels (virtual focal f) of bearing b1 from the epipolar line of b0, for camera
/// 1's pose in camera 0's frame T_C0_C1.
double epipolarErrorPx(const Eigen::Vector3d& b0, const Eigen::Vector3d& b1, const SE3& T_C0_C1, double f) {
  const SE3 T_C1_C0 = T_C0_C1.inverse();
  const Eigen::Matrix3d E = so3::hat(T_C1_C0.translation()) * T_C1_C0.rotation();
  const Eigen::Vector3d line = E * (b0 / b0.z());
  const Eigen::Vector3d x1 = b1 / b1.z();
  return f * std::abs(x1.dot(line)) / line.head<2>().norm();
}

struct TrackingRun {
  std::vector<FeatureFrame> frames;
  std::vector<Timestamp> stamps;
  std::vector<camera::CameraCalibration> cameras;
};

TrackingRun track(const fs::path& dataset, std::size_t n_frames, const LkOptions& options = {}) {
  io::EurocReader reader(dataset);
  TrackingRun run;
  run.cameras = reader.cameras();
  LkTracker tracker(reader.cameras(), makeExtractor("gftt"), TrackerOptions{}, options);
  while (auto m = reader.next()) {
    const auto* f = std::get_if<ImageFrame>(&*m);
    if (!f) continue;
    run.frames.push_back(tracker.track(f->t_ns, f->seq, {&f->images[0].get(), &f->images[1].get()}));
    run.stamps.push_back(f->t_ns);
    if (run.frames.size() == n_frames) break;
  }
  return run;
}

TEST(LkTracker, RealClipKeepsTheCapFilledAndStereoMatchesAreEpipolar) {
  DLVINS_REQUIRE_SHARED();
  // Without the epipolar gate, so the check below measures LK's own stereo matches.
  LkOptions ungated;
  ungated.stereo_epipolar_px = 0.0;
  const TrackingRun run = track(t::sharedDir() / "data/euroc_MH_01_easy_clip", 60, ungated);
  ASSERT_EQ(run.frames.size(), 60u);
  const SE3 T_C0_C1 = run.cameras[0].T_B_C.inverse() * run.cameras[1].T_B_C;
  std::vector<double> counts, stereo_ratio, epi, lengths;
  for (const auto& f : run.frames) {
    EXPECT_TRUE(f.failure.empty()) << f.failure;
    counts.push_back(static_cast<double>(f.cameras[0].size()));
    stereo_ratio.push_back(static_cast<double>(f.cameras[1].size()) / static_cast<double>(f.cameras[0].size()));
    std::map<std::uint64_t, Eigen::Vector3d> left;
    for (std::size_t k = 0; k < f.cameras[0].size(); ++k) left[f.cameras[0].ids[k]] = f.cameras[0].bearings[k];
    for (std::size_t k = 0; k < f.cameras[1].size(); ++k)
      epi.push_back(epipolarErrorPx(left.at(f.cameras[1].ids[k]), f.cameras[1].bearings[k], T_C0_C1, 458.0));
    for (const int l : f.cameras[0].track_lengths) lengths.push_back(l);
  }
  // GFTT (quality 0.01, 30 px spacing) finds 130-210 corners per 752x480 frame of the hall.
  EXPECT_GE(percentile(counts, 50), 130.0);
  EXPECT_LE(*std::max_element(counts.begin(), counts.end()), 256.0);
  // Measured here: about 45 % of cam0 tracks pass LK + the 0.5 px forward-backward check in cam1
  // (the EuRoC pair differs in exposure; VINS-Fusion's LK stereo behaves alike).
  EXPECT_GE(percentile(stereo_ratio, 50), 0.3);
  // Calibrated stereo: matches lie on their epipolar lines (EuRoC calibration ~0.1-0.3 px).
  EXPECT_LT(percentile(epi, 50), 0.5) << "p90 " << percentile(epi, 90) << " p95 " << percentile(epi, 95);
  EXPECT_LT(percentile(epi, 90), 2.0);
  EXPECT_GE(percentile(lengths, 50), 5.0) << "tracks persist over frames";
  // The default epipolar gate keeps most matches.
  const TrackingRun gated = track(t::sharedDir() / "data/euroc_MH_01_easy_clip", 60);
  std::vector<double> gated_ratio;
  for (const auto& f : gated.frames)
    gated_ratio.push_back(static_cast<double>(f.cameras[1].size()) / static_cast<double>(f.cameras[0].size()));
  EXPECT_GE(percentile(gated_ratio, 50), 0.9 * percentile(stereo_ratio, 50));
}

TEST(LkTracker, SimulatedTracksFollowTheExactGeometry) {
  const fs::path dir = t::makeTempDir("lk");
  sim::SimulationOptions o;
  o.motion.preset = "handheld";
  o.motion.duration_s = 2.0;
  o.motion.start_s = 8.0;  // flying, after the shake
  sim::simulateSequence(dir / "seq", o);
  const TrackingRun run = track(dir / "seq", 41);
  io::EurocReader reader(dir / "seq");
  const io::Trajectory gt = *reader.groundTruth();
  const auto pose_at = [&](Timestamp ts) {
    const auto it = std::lower_bound(gt.stamps.begin(), gt.stamps.end(), ts);
    return gt.poses[static_cast<std::size_t>(it - gt.stamps.begin())] * run.cameras[0].T_B_C;
  };
  std::vector<double> epi;
  std::size_t tracked = 0;
  for (std::size_t k = 1; k < run.frames.size(); ++k) {
    const SE3 T_C0_C1 = pose_at(run.stamps[k - 1]).inverse() * pose_at(run.stamps[k]);
    std::map<std::uint64_t, Eigen::Vector3d> prev;
    for (std::size_t i = 0; i < run.frames[k - 1].cameras[0].size(); ++i)
      prev[run.frames[k - 1].cameras[0].ids[i]] = run.frames[k - 1].cameras[0].bearings[i];
    const auto& cur = run.frames[k].cameras[0];
    for (std::size_t i = 0; i < cur.size(); ++i) {
      const auto it = prev.find(cur.ids[i]);
      if (it == prev.end()) continue;
      ++tracked;
      if ((T_C0_C1.translation()).norm() > 1e-3) epi.push_back(epipolarErrorPx(it->second, cur.bearings[i], T_C0_C1, 458.0));
    }
  }
  EXPECT_GT(tracked, 40u * 150u);
  EXPECT_LT(percentile(epi, 50), 0.3);
  EXPECT_LT(percentile(epi, 95), 1.0);
}

TEST(LkTracker, DeterministicAndRejectsWrongImages) {
  DLVINS_REQUIRE_SHARED();
  const TrackingRun a = track(t::sharedDir() / "data/euroc_MH_01_easy_clip", 10);
  const TrackingRun b = track(t::sharedDir() / "data/euroc_MH_01_easy_clip", 10);
  for (std::size_t k = 0; k < a.frames.size(); ++k) {
    EXPECT_EQ(a.frames[k].cameras[0].ids, b.frames[k].cameras[0].ids);
    EXPECT_EQ(a.frames[k].cameras[1].keypoints_px, b.frames[k].cameras[1].keypoints_px);
  }
  LkTracker tracker(a.cameras, makeExtractor("gftt"));
  Image8U small;
  small.width = 100;
  small.height = 100;
  small.pixels.assign(10000, 0);
  try {
    tracker.track(0, 0, {&small});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("100x100"));
  }
}

TEST(Extractor, GfttRespectsCapMaskAndSpacing) {
  DLVINS_REQUIRE_SHARED();
  io::EurocReader reader(t::sharedDir() / "data/euroc_MH_01_easy_clip", {.max_cameras = 1});
  std::optional<ImageFrame> frame;
  while (auto m = reader.next())
    if (auto* f = std::get_if<ImageFrame>(&*m)) {
      frame = *f;
      break;
    }
  const Image8U& img = frame->images[0].get();
  auto gftt = makeExtractor("gftt");
  const Keypoints all = gftt->extract(img, 150, nullptr);
  EXPECT_EQ(all.size(), 150u);
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_GE(all.scores[i], 0.0f);
    EXPECT_LE(all.scores[i], 1.0f);
    for (std::size_t j = i + 1; j < all.size(); ++j) EXPECT_GE((all.px[i] - all.px[j]).norm(), 29.0);
  }
  Mask left_only;
  left_only.width = img.width;
  left_only.height = img.height;
  left_only.pixels.assign(img.pixels.size(), 0);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width / 2; ++x) left_only.pixels[static_cast<std::size_t>(y) * img.width + x] = 255;
  for (const auto& p : gftt->extract(img, 100, &left_only).px) EXPECT_LT(p.x(), img.width / 2.0);
  try {
    makeExtractor("orb");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("gftt"));
  }
}

}  // namespace
}  // namespace dlvins::frontend
