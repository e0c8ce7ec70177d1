// SIFT extractor on the real EuRoC clip: cap, mask, scores, RootSIFT descriptors, the pixel
// convention and orientations under exact image rotations, and epipolar consistency of mutual
// nearest-neighbour matches between cam0 and cam1 (the calibration is the independent truth).
#include "dlvins/frontend/extract/sift_extractor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>

#include <gtest/gtest.h>

#include "dlvins/io/image_io.h"
#include "support/euroc_stereo.h"
#include "support/test_paths.h"

namespace dlvins::frontend {
namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;

constexpr double kPi = std::numbers::pi;

/// The clip's `index`-th frame of camera `cam` (sorted by timestamp file name).
Image8U clipImage(int cam, std::size_t index = 0) {
  const fs::path dir = t::eurocClipMav0() / "cam0/data";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".png") files.push_back(e.path().filename());
  std::sort(files.begin(), files.end());
  return io::readGrayImage(t::eurocClipMav0() / (cam == 0 ? "cam0/data" : "cam1/data") / files.at(index));
}

/// The image rotated by 90 degrees (quarter turns, +x towards +y) exactly, and where a pixel goes.
struct Rotated {
  Image8U image;
  int quarter_turns;
  int w, h;  ///< size of the source image
  Eigen::Vector2d map(const Eigen::Vector2d& p) const {
    if (quarter_turns == 1) return {h - 1 - p.y(), p.x()};  // clockwise as displayed
    return {w - 1 - p.x(), h - 1 - p.y()};                  // half turn
  }
};

Rotated rotate(const Image8U& src, int quarter_turns) {
  Rotated r{Image8U{}, quarter_turns, src.width, src.height};
  r.image.width = quarter_turns == 1 ? src.height : src.width;
  r.image.height = quarter_turns == 1 ? src.width : src.height;
  r.image.pixels.resize(src.pixels.size());
  for (int y = 0; y < src.height; ++y)
    for (int x = 0; x < src.width; ++x) {
      const Eigen::Vector2d q = r.map(Eigen::Vector2d(x, y));
      r.image.pixels[static_cast<std::size_t>(q.y()) * r.image.width + static_cast<std::size_t>(q.x())] = src.at(x, y);
    }
  return r;
}

double wrapPi(double a) { return std::remainder(a, 2.0 * kPi); }

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

TEST(SiftExtractor, CapScoresScalesAndRootSiftDescriptors) {
  DLVINS_REQUIRE_SHARED();
  const Image8U img = clipImage(0);
  const auto sift = makeExtractor("sift");
  EXPECT_EQ(sift->name(), "sift");
  const auto t0 = std::chrono::steady_clock::now();
  const Keypoints k = sift->extract(img, 500, nullptr);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[sift] " << k.size() << " keypoints (cap 500) in " << ms << " ms with descriptors, 752x480\n";
  ASSERT_EQ(k.size(), 500u);  // the textured hall has thousands of DoG extrema
  ASSERT_EQ(k.scores.size(), k.size());
  ASSERT_EQ(k.scales.size(), k.size());
  ASSERT_EQ(k.orientations.size(), k.size());
  ASSERT_EQ(k.descriptors.rows(), static_cast<Eigen::Index>(k.size()));
  ASSERT_EQ(k.descriptors.cols(), 128);
  EXPECT_FLOAT_EQ(k.scores.front(), 1.0f);
  for (std::size_t i = 0; i < k.size(); ++i) {
    EXPECT_GE(k.scores[i], 0.0f);
    EXPECT_LE(k.scores[i], 1.0f);
    if (i > 0) {
      EXPECT_LE(k.scores[i], k.scores[i - 1]) << "not sorted at " << i;
    }
    EXPECT_GT(k.scales[i], 0.0f);
    EXPECT_GE(k.orientations[i], 0.0f);
    EXPECT_LT(k.orientations[i], 2.0 * kPi);
    EXPECT_GE(k.px[i].x(), -0.5);
    EXPECT_GE(k.px[i].y(), -0.5);
    EXPECT_LT(k.px[i].x(), img.width - 0.5);
    EXPECT_LT(k.px[i].y(), img.height - 0.5);
    EXPECT_GE(k.descriptors.row(static_cast<Eigen::Index>(i)).minCoeff(), 0.0f);
    EXPECT_NEAR(k.descriptors.row(static_cast<Eigen::Index>(i)).norm(), 1.0f, 1e-4f);
  }
  // One keypoint per pixel (OpenCV's duplicates for secondary orientations are merged).
  for (std::size_t i = 0; i < k.size(); ++i)
    for (std::size_t j = i + 1; j < k.size(); ++j)
      EXPECT_FALSE(std::lround(k.px[i].x()) == std::lround(k.px[j].x()) &&
                   std::lround(k.px[i].y()) == std::lround(k.px[j].y()));
  // Fewer than the cap when asked; none for a zero cap.
  EXPECT_EQ(sift->extract(img, 37, nullptr).size(), 37u);
  EXPECT_EQ(sift->extract(img, 0, nullptr).size(), 0u);
  // Without descriptors (LK): same keypoints, no descriptor matrix.
  ExtractorOptions no_desc;
  no_desc.descriptors = false;
  const auto t1 = std::chrono::steady_clock::now();
  const Keypoints kn = makeExtractor("sift", no_desc)->extract(img, 500, nullptr);
  std::cout << "[sift] without descriptors: "
            << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count() << " ms\n";
  EXPECT_EQ(kn.descriptors.size(), 0);
  ASSERT_EQ(kn.size(), k.size());
  for (std::size_t i = 0; i < k.size(); ++i) EXPECT_EQ(kn.px[i], k.px[i]);
}

TEST(SiftExtractor, RespectsTheMask) {
  DLVINS_REQUIRE_SHARED();
  const Image8U img = clipImage(0);
  Mask mask{img.width, img.height, 1, std::vector<std::uint8_t>(img.pixels.size(), 0)};
  // Allowed: the left half except a 100 px square hole.
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width / 2; ++x)
      if (!(x >= 150 && x < 250 && y >= 150 && y < 250)) mask.pixels[static_cast<std::size_t>(y) * img.width + x] = 255;
  const Keypoints k = SiftExtractor(ExtractorOptions{}).extract(img, 300, &mask);
  EXPECT_GT(k.size(), 100u);
  for (const auto& p : k.px)
    EXPECT_EQ(mask.at(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))), 255)
        << p.transpose();
}

TEST(SiftExtractor, PixelConventionAndOrientationFollowExactRotations) {
  DLVINS_REQUIRE_SHARED();
  const Image8U img = clipImage(0);
  SiftExtractor sift(ExtractorOptions{});
  const Keypoints k = sift.extract(img, 1500, nullptr);
  for (const int turns : {1, 2}) {
    const Rotated r = rotate(img, turns);
    const Keypoints kr = sift.extract(r.image, 3000, nullptr);
    std::vector<double> dx, dy, dori;
    for (std::size_t i = 0; i < k.size(); ++i) {
      const Eigen::Vector2d q = r.map(k.px[i]);
      double best = 0.5;
      int found = -1;
      for (std::size_t j = 0; j < kr.size(); ++j) {
        const double d = (kr.px[j] - q).norm();
        if (d < best && std::abs(std::log(kr.scales[j] / k.scales[i])) < 0.1) {
          best = d;
          found = static_cast<int>(j);
        }
      }
      if (found < 0) continue;
      dx.push_back(kr.px[found].x() - q.x());
      dy.push_back(kr.px[found].y() - q.y());
      dori.push_back(std::abs(wrapPi(kr.orientations[found] - k.orientations[i] - turns * kPi / 2)));
    }
    const double within10 =
        static_cast<double>(std::count_if(dori.begin(), dori.end(), [](double a) { return a < 10.0 * kPi / 180; })) /
        static_cast<double>(dori.size());
    std::cout << "[sift] rotation by " << 90 * turns << " deg: " << dori.size() << "/" << k.size()
              << " keypoints found again; position offset median (" << median(dx) << ", " << median(dy)
              << ") px; orientation error median " << median(dori) * 180 / kPi << " deg, " << 100 * within10
              << " % within 10 deg\n";
    ASSERT_GT(dori.size(), k.size() / 2);
    // (0,0) = centre of the top-left pixel: OpenCV's uncorrected positions would be off by 0.5 px
    // here (2 x its 0.25 px offset) in x (quarter turn) or in x and y (half turn).
    EXPECT_LT(std::abs(median(dx)), 0.1);
    EXPECT_LT(std::abs(median(dy)), 0.1);
    // The orientation turns with the image (+x towards +y).
    EXPECT_LT(median(dori), 3.0 * kPi / 180);
    EXPECT_GT(within10, 0.85);
  }
}

TEST(SiftExtractor, StereoMutualNearestNeighboursAreEpipolar) {
  DLVINS_REQUIRE_SHARED();
  const t::EurocStereo stereo = t::loadEurocStereo();
  SiftExtractor sift(ExtractorOptions{});
  int matches = 0, consistent = 0, ratio_matches = 0, ratio_consistent = 0;
  std::vector<double> counts, ratio_d;
  for (const std::size_t frame : {std::size_t{0}, std::size_t{100}, std::size_t{200}}) {
    const Keypoints k0 = sift.extract(clipImage(0, frame), 1000, nullptr);
    const Keypoints k1 = sift.extract(clipImage(1, frame), 1000, nullptr);
    counts.push_back(static_cast<double>(k0.size()));
    counts.push_back(static_cast<double>(k1.size()));
    const Eigen::MatrixXf sim = k0.descriptors * k1.descriptors.transpose();
    for (Eigen::Index i = 0; i < sim.rows(); ++i) {
      Eigen::Index j = 0, back = 0;
      const float best = sim.row(i).maxCoeff(&j);
      sim.col(j).maxCoeff(&back);
      if (back != i) continue;
      Eigen::RowVectorXf others = sim.row(i);
      others(j) = -1.0f;
      // Lowe's ratio on descriptor distances (unit vectors: d^2 = 2 - 2 cos).
      const bool distinct = std::sqrt(std::max(0.0f, 2.0f - 2.0f * best)) <
                            0.8f * std::sqrt(std::max(0.0f, 2.0f - 2.0f * others.maxCoeff()));
      Eigen::Vector3d f0, f1;
      if (!stereo.cam0.model->unproject(k0.px[static_cast<std::size_t>(i)], f0) ||
          !stereo.cam1.model->unproject(k1.px[static_cast<std::size_t>(j)], f1))
        continue;
      ++matches;
      // x0^T E x1 = 0; distance of x0 from the line E x1, in pixels of cam0's focal (458).
      const Eigen::Vector3d line = stereo.E * (f1 / f1.z());
      const double d = 458.0 * std::abs((f0 / f0.z()).dot(line)) / line.head<2>().norm();
      consistent += d < 2.0;
      ratio_matches += distinct;
      ratio_consistent += distinct && d < 2.0;
      if (distinct) ratio_d.push_back(d);
    }
  }
  const double share = static_cast<double>(consistent) / matches;
  const double ratio_share = static_cast<double>(ratio_consistent) / ratio_matches;
  for (const double b : {0.5, 2.0, 5.0})
    std::cout << "[sift] ratio matches within " << b
              << " px: " << std::count_if(ratio_d.begin(), ratio_d.end(), [b](double d) { return d < b; }) << "\n";
  std::cout << "[sift] cam0-cam1 mutual nearest neighbours over 3 stereo pairs: " << matches << " matches, "
            << 100 * share << " % within 2 px of the epipolar line (keypoints per image " << counts.front()
            << "...); with Lowe's ratio 0.8: " << ratio_matches << " matches, " << 100 * ratio_share << " %\n";
  // Mutual NN alone keeps repeated structure of the hall (measured 77 %). With the ratio test 92 %
  // are within 2 px and 71 % within 0.5 px; most of the rest lie 2-5 px off (coarse-octave
  // keypoints localize to a fraction of their scale), 2 % beyond 20 px (mismatches).
  EXPECT_GT(matches, 600);
  EXPECT_GT(share, 0.7);
  EXPECT_GT(ratio_matches, 300);
  EXPECT_GT(ratio_share, 0.88);
}

}  // namespace
}  // namespace dlvins::frontend
