#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/sim/box_world.h"
#include "dlvins/sim/renderer.h"
#include "dlvins/sim/texture.h"
#include "dlvins/sim/world.h"
#include "support/test_paths.h"
#include "unit/sim/render_test_scene.h"

namespace dlvins::sim {
namespace {

using testing::bilinear;
using testing::eurocCam0;
using testing::eurocCam1;
using testing::figureEight;
using testing::lookAlong;
using testing::poseAlong;
using testing::toFloat;

constexpr int kWidth = 752;
constexpr int kHeight = 480;

PhotometricOptions noiseless() {
  PhotometricOptions options;
  options.noise_sigma = 0.0;
  options.vignetting = 0.0;
  options.gain = 1.0;
  return options;
}

struct Rendered {
  Image8U image;
  std::vector<float> radiance;
  std::vector<float> range;
};

Rendered render(const Renderer& renderer, const SE3& T_W_C, const PhotometricOptions& photometric = noiseless()) {
  Rendered out;
  renderer.renderRadiance(std::span<const SE3>(&T_W_C, 1), out.radiance, &out.range);
  std::mt19937_64 rng(1);
  renderer.expose(out.radiance, photometric, rng, out.image);
  return out;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

struct Consistency {
  int checked = 0;
  double median_abs = 0.0;
  double within6 = 0.0;
};

/// Warps pixels of A into B through A's range and the camera models; compares grey levels where B
/// sees the same surface point (B's range agrees with the transformed depth around the point).
Consistency photometricConsistency(const Renderer& a, const SE3& T_W_A, const Renderer& b, const SE3& T_W_B) {
  const Rendered ra = render(a, T_W_A), rb = render(b, T_W_B);
  const std::vector<float> grey_b = toFloat(rb.image);
  const SE3 T_B_A = T_W_B.inverse() * T_W_A;
  std::vector<double> diffs;
  for (int y = 4; y < kHeight - 4; y += 5) {
    for (int x = 4; x < kWidth - 4; x += 5) {
      const float range = ra.range[static_cast<std::size_t>(y) * kWidth + x];
      if (!(range > 0.0f)) continue;
      Eigen::Vector3d bearing;
      if (!a.camera().unproject(Eigen::Vector2d(x, y), bearing)) continue;
      const Eigen::Vector3d p_B = T_B_A * (static_cast<double>(range) * bearing.normalized());
      Eigen::Vector2d uv;
      if (!b.camera().project(p_B, uv) || !b.camera().inImage(uv, 2.0)) continue;
      const double depth = p_B.norm();
      const int u0 = static_cast<int>(std::floor(uv.x())), v0 = static_cast<int>(std::floor(uv.y()));
      bool same_surface = true;
      for (int dy = 0; dy <= 1; ++dy)
        for (int dx = 0; dx <= 1; ++dx) {
          const double rb_k = rb.range[static_cast<std::size_t>(v0 + dy) * kWidth + u0 + dx];
          same_surface = same_surface && std::abs(rb_k - depth) < 0.02 * depth + 0.01;
        }
      if (!same_surface) continue;
      const double expected = ra.image.at(x, y);
      diffs.push_back(std::abs(bilinear(grey_b, kWidth, kHeight, uv.x(), uv.y()) - expected));
    }
  }
  Consistency c;
  c.checked = static_cast<int>(diffs.size());
  if (diffs.empty()) return c;
  c.median_abs = median(diffs);
  c.within6 = static_cast<double>(std::count_if(diffs.begin(), diffs.end(), [](double d) { return d <= 6.0; })) /
              static_cast<double>(diffs.size());
  return c;
}

class RendererWorlds : public ::testing::TestWithParam<const char*> {};

TEST_P(RendererWorlds, PhotometricConsistencyWithANearbyFrame) {
  const auto positions = figureEight(2000);
  WorldOptions options;
  options.name = GetParam();
  const auto world = World::build(positions, options);
  const Renderer renderer(world, eurocCam0());
  for (std::size_t i : {0u, 400u, 900u, 1500u}) {
    // 4 samples later: ~5 cm further and a few degrees turned.
    const SE3 A = poseAlong(positions, i), B = poseAlong(positions, i + 4);
    ASSERT_GT((A.translation() - B.translation()).norm(), 0.03);
    const Consistency c = photometricConsistency(renderer, A, renderer, B);
    std::printf("[%s nearby %zu] checked %d, median |diff| %.2f, within 6 levels %.1f %%\n", GetParam(), i, c.checked,
                c.median_abs, 100.0 * c.within6);
    EXPECT_GT(c.checked, 8000);
    EXPECT_LT(c.median_abs, 2.0);
    EXPECT_GE(c.within6, 0.90);
  }
}

TEST_P(RendererWorlds, PhotometricConsistencyWithTheStereoPartner) {
  const auto positions = figureEight(2000);
  WorldOptions options;
  options.name = GetParam();
  const auto world = World::build(positions, options);
  const Renderer cam0(world, eurocCam0()), cam1(world, eurocCam1());
  const SE3 T_C0_C1 = testing::eurocT_B_C0().inverse() * testing::eurocT_B_C1();
  ASSERT_NEAR(T_C0_C1.translation().norm(), 0.110, 0.002);  // EuRoC's 11 cm baseline
  for (std::size_t i : {100u, 700u, 1300u}) {
    const SE3 T_W_C0 = poseAlong(positions, i);
    const Consistency c = photometricConsistency(cam0, T_W_C0, cam1, T_W_C0 * T_C0_C1);
    std::printf("[%s stereo %zu] checked %d, median |diff| %.2f, within 6 levels %.1f %%\n", GetParam(), i, c.checked,
                c.median_abs, 100.0 * c.within6);
    EXPECT_GT(c.checked, 8000);
    EXPECT_LT(c.median_abs, 2.0);
    EXPECT_GE(c.within6, 0.90);
  }
}

/// Shi-Tomasi response (smaller eigenvalue of the 3x3 structure tensor, central differences).
std::vector<float> minEigenvalue(const Image8U& image) {
  const int w = image.width, h = image.height;
  std::vector<float> gx(static_cast<std::size_t>(w) * h, 0.0f), gy(gx.size(), 0.0f), out(gx.size(), 0.0f);
  for (int y = 1; y < h - 1; ++y)
    for (int x = 1; x < w - 1; ++x) {
      gx[static_cast<std::size_t>(y) * w + x] = 0.5f * (image.at(x + 1, y) - image.at(x - 1, y));
      gy[static_cast<std::size_t>(y) * w + x] = 0.5f * (image.at(x, y + 1) - image.at(x, y - 1));
    }
  for (int y = 2; y < h - 2; ++y)
    for (int x = 2; x < w - 2; ++x) {
      double a = 0, b = 0, c = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const std::size_t k = static_cast<std::size_t>(y + dy) * w + x + dx;
          a += gx[k] * gx[k];
          b += gx[k] * gy[k];
          c += gy[k] * gy[k];
        }
      out[static_cast<std::size_t>(y) * w + x] =
          static_cast<float>(0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b));
    }
  return out;
}

/// Fraction of 32 x 32 blocks that contain a corner at least `threshold` strong.
double blocksWithCorners(const Image8U& image, float threshold) {
  const std::vector<float> response = minEigenvalue(image);
  int blocks = 0, textured = 0;
  for (int by = 0; by + 32 <= image.height; by += 32)
    for (int bx = 0; bx + 32 <= image.width; bx += 32) {
      float best = 0.0f;
      for (int y = by; y < by + 32; ++y)
        for (int x = bx; x < bx + 32; ++x)
          best = std::max(best, response[static_cast<std::size_t>(y) * image.width + x]);
      ++blocks;
      textured += best >= threshold;
    }
  return static_cast<double>(textured) / blocks;
}

// A corner of 10 grey levels contrast over a pixel gives ~ 3 * 5^2 = 75 on both axes; image noise
// (1.5 levels) alone gives < 15.
constexpr float kCornerThreshold = 60.0f;

TEST_P(RendererWorlds, MostBlocksOfEveryFrameHaveCorners) {
  const auto positions = figureEight(2000);
  WorldOptions options;
  options.name = GetParam();
  const Renderer renderer(World::build(positions, options), eurocCam0());
  for (std::size_t i = 0; i < positions.size(); i += 250) {
    const Rendered r = render(renderer, poseAlong(positions, i));
    const double fraction = blocksWithCorners(r.image, kCornerThreshold);
    std::printf("[%s frame %zu] %.1f %% of 32x32 blocks with a corner\n", GetParam(), i, 100.0 * fraction);
    EXPECT_GE(fraction, 0.9) << "frame " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Sim, RendererWorlds, ::testing::Values("room", "hall"));

TEST(Renderer, FlatGreyImageHasNoCornersSoTheMeasureCanFail) {
  Image8U flat;
  flat.width = kWidth;
  flat.height = kHeight;
  flat.pixels.assign(static_cast<std::size_t>(kWidth) * kHeight, 128);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 1.5);
  for (auto& p : flat.pixels) p = static_cast<std::uint8_t>(std::lround(128 + noise(rng)));
  EXPECT_LT(blocksWithCorners(flat, kCornerThreshold), 0.05);
}

TEST(Renderer, PhotoTexturedFramesHaveCorners) {
  DLVINS_REQUIRE_SHARED();
  const auto positions = figureEight(1000);
  WorldOptions options;
  options.textures_dir = (dlvins::testing::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data").string();
  const Renderer renderer(World::build(positions, options), eurocCam0());
  for (std::size_t i = 0; i < positions.size(); i += 250) {
    const Rendered r = render(renderer, poseAlong(positions, i));
    const double fraction = blocksWithCorners(r.image, kCornerThreshold);
    std::printf("[photos frame %zu] %.1f %% of 32x32 blocks with a corner\n", i, 100.0 * fraction);
    EXPECT_GE(fraction, 0.75) << "frame " << i;
  }
}

/// A room [-4, 12] x [-6, 6] x [0, 4] without obstacles: walls at known places.
std::shared_ptr<const BoxWorld> emptyRoom(int texture_log2 = 9) {
  BoxWorldLayout layout;
  layout.room_lo = Eigen::Vector3d(-4, -6, 0);
  layout.room_hi = Eigen::Vector3d(12, 6, 4);
  std::vector<Texture> textures;
  textures.push_back(Texture::procedural(21, texture_log2));
  return std::make_shared<BoxWorld>(layout, std::move(textures));
}

TEST(Renderer, RangeIsTheAnalyticDistanceToTheWall) {
  const auto world = emptyRoom();
  const auto camera = eurocCam0();
  const Renderer renderer(world, camera);
  // Facing the +x wall (x = 12) from x = 1, turned 10 degrees: the wall, floor and ceiling.
  const Eigen::Vector3d origin(1.0, 0.3, 2.0);
  const SE3 T_W_C = lookAlong(origin, Eigen::Vector3d(std::cos(0.17), std::sin(0.17), 0.0));
  const Rendered r = render(renderer, T_W_C);
  double worst = 0.0;
  for (int y = 0; y < kHeight; y += 3)
    for (int x = 0; x < kWidth; x += 3) {
      Eigen::Vector3d bearing;
      ASSERT_TRUE(camera->unproject(Eigen::Vector2d(x, y), bearing));
      const Eigen::Vector3d d = T_W_C.rotation() * bearing.normalized();
      double truth = 1e9;  // the nearest exit plane of the room
      for (int a = 0; a < 3; ++a) {
        if (d[a] > 0) truth = std::min(truth, (world->layout().room_hi[a] - origin[a]) / d[a]);
        if (d[a] < 0) truth = std::min(truth, (world->layout().room_lo[a] - origin[a]) / d[a]);
      }
      worst = std::max(worst, std::abs(r.range[static_cast<std::size_t>(y) * kWidth + x] - truth) / truth);
    }
  EXPECT_LT(worst, 2e-5);  // float precision
}

TEST(Renderer, RendersWhatWorldCastReturns) {
  // The renderer's batch path (float, per-tile culling) against World::cast (double, all blocks).
  const auto positions = figureEight(1000);
  const auto camera = eurocCam0();
  for (const char* name : {"room", "hall"}) {
    WorldOptions options;
    options.name = name;
    const auto world = World::build(positions, options);
    const Renderer renderer(world, camera);
    for (std::size_t pose : {123u, 480u, 777u}) {
      const SE3 T_W_C = poseAlong(positions, pose);
      const Rendered r = render(renderer, T_W_C);
      int checked = 0, close = 0, range_ok = 0;
      for (int y = 1; y < kHeight - 1; y += 5)
        for (int x = 1; x < kWidth - 1; x += 5) {
          Eigen::Vector3d b, bx, by;
          ASSERT_TRUE(camera->unproject(Eigen::Vector2d(x, y), b));
          ASSERT_TRUE(camera->unproject(Eigen::Vector2d(x + 1, y), bx));
          ASSERT_TRUE(camera->unproject(Eigen::Vector2d(x, y + 1), by));
          const double footprint = std::max(std::acos(std::min(1.0, b.normalized().dot(bx.normalized()))),
                                            std::acos(std::min(1.0, b.normalized().dot(by.normalized()))));
          RayHit hit;
          ASSERT_TRUE(world->cast(T_W_C.translation(), T_W_C.rotation() * b.normalized(), footprint, hit));
          const std::size_t i = static_cast<std::size_t>(y) * kWidth + x;
          ++checked;
          range_ok += std::abs(r.range[i] - hit.range) <= 1e-4 * hit.range;
          close += std::abs(r.radiance[i] - hit.radiance) < 2e-3f;
        }
      EXPECT_EQ(range_ok, checked) << name << " pose " << pose;
      EXPECT_GT(close, 0.98 * checked) << name << " pose " << pose;
    }
  }
}

TEST(Renderer, FarGrazingViewIsTemporallyStableUnlikePointSampling) {
  // A 220 m long hall; the camera 1 m above the floor looks along it: the lower image half sees the
  // floor from 2 m to 200 m away at grazing angles, where point sampling aliases.
  BoxWorldLayout layout;
  layout.room_lo = Eigen::Vector3d(-10, -30, 0);
  layout.room_hi = Eigen::Vector3d(210, 30, 20);
  for (SurfaceMap& map : layout.room_faces) map.texel_m = 0.006;
  std::vector<Texture> textures;
  textures.push_back(Texture::procedural(77, 11));
  const float texture_mean = textures[0].mean();
  const auto world = std::make_shared<BoxWorld>(layout, std::move(textures));
  const auto camera = eurocCam0();
  const Renderer renderer(world, camera);
  const SE3 A = lookAlong(Eigen::Vector3d(0, 0, 1.0), Eigen::Vector3d::UnitX());
  SE3 B = A;
  B.translation() += Eigen::Vector3d(0.0, 0.013, 0.0);  // 1.3 cm: a third of a pixel at 10 m

  std::vector<float> fa, fb, range;
  renderer.renderRadiance(std::span<const SE3>(&A, 1), fa, &range);
  renderer.renderRadiance(std::span<const SE3>(&B, 1), fb, nullptr);
  double filtered_change = 0, point_change = 0;
  double far_sum = 0, far_sum2 = 0, far_point_sum = 0, far_point_sum2 = 0;
  int n = 0, n_far = 0;
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * kWidth + x;
      Eigen::Vector3d bearing;
      ASSERT_TRUE(camera->unproject(Eigen::Vector2d(x, y), bearing));
      const Eigen::Vector3d d = A.rotation() * bearing.normalized();
      if (d.z() >= 0.0 || range[i] < 10.0f) continue;  // far floor only
      RayHit pa, pb;                                   // point-sampled reference: footprint 0
      ASSERT_TRUE(world->cast(A.translation(), d, 0.0, pa));
      ASSERT_TRUE(world->cast(B.translation(), d, 0.0, pb));
      filtered_change += std::abs(fa[i] - fb[i]);
      point_change += std::abs(pa.radiance - pb.radiance);
      ++n;
      if (range[i] > 40.0f) {
        far_sum += fa[i];
        far_sum2 += fa[i] * fa[i];
        far_point_sum += pa.radiance;
        far_point_sum2 += pa.radiance * pa.radiance;
        ++n_far;
      }
    }
  ASSERT_GT(n, 15000);
  ASSERT_GT(n_far, 4000);
  filtered_change /= n;
  point_change /= n;
  const double far_mean = far_sum / n_far, far_std = std::sqrt(far_sum2 / n_far - far_mean * far_mean);
  const double point_mean = far_point_sum / n_far;
  const double point_std = std::sqrt(far_point_sum2 / n_far - point_mean * point_mean);
  std::printf(
      "[anti-aliasing] mean |change| for a 1.3 cm shift: filtered %.2f, point-sampled %.2f grey levels; "
      "beyond 40 m: filtered %.3f +- %.3f, point-sampled %.3f +- %.3f, texture mean %.3f\n",
      255 * filtered_change, 255 * point_change, far_mean, far_std, point_mean, point_std, texture_mean);
  EXPECT_LT(filtered_change, 0.2 * point_change);
  EXPECT_LT(255 * filtered_change, 1.5);
  EXPECT_NEAR(far_mean, texture_mean, 0.03);
  EXPECT_LT(far_std, 0.25 * point_std);
}

TEST(Renderer, MotionBlurAveragesThePosesAndRangeIsTheMiddleOne) {
  const auto positions = figureEight(500);
  const Renderer renderer(World::build(positions, WorldOptions{}), eurocCam0());
  const std::vector<SE3> poses{poseAlong(positions, 10), poseAlong(positions, 11), poseAlong(positions, 12)};
  std::vector<float> blurred, range, single[3], single_range;
  renderer.renderRadiance(poses, blurred, &range);
  for (int k = 0; k < 3; ++k)
    renderer.renderRadiance(std::span<const SE3>(&poses[static_cast<std::size_t>(k)], 1), single[k],
                            k == 1 ? &single_range : nullptr);
  double max_err = 0.0, change = 0.0;
  for (std::size_t i = 0; i < blurred.size(); ++i) {
    max_err = std::max(max_err, std::abs(blurred[i] - (single[0][i] + single[1][i] + single[2][i]) / 3.0));
    change += std::abs(blurred[i] - single[1][i]);
  }
  EXPECT_LT(max_err, 1e-5);
  EXPECT_GT(change / blurred.size(), 1e-3);  // the poses differ, so blur changes the image
  EXPECT_EQ(range, single_range);
  EXPECT_THROW(renderer.renderRadiance({}, blurred, nullptr), std::invalid_argument);
  const SE3 outside = lookAlong(Eigen::Vector3d(0, 0, 1000), Eigen::Vector3d::UnitX());
  EXPECT_THROW(renderer.renderRadiance(std::span<const SE3>(&outside, 1), blurred, nullptr), std::invalid_argument);
}

TEST(Renderer, ExposeAppliesGainVignettingAndGaussianNoise) {
  const auto world = emptyRoom();
  const Renderer renderer(world, eurocCam0());
  const std::size_t n = static_cast<std::size_t>(kWidth) * kHeight;
  const std::vector<float> half(n, 0.5f);
  std::mt19937_64 rng(9);
  Image8U image;
  renderer.expose(half, noiseless(), rng, image);
  EXPECT_EQ(image.width, kWidth);
  EXPECT_EQ(image.height, kHeight);
  EXPECT_EQ(image.channels, 1);
  EXPECT_TRUE(std::all_of(image.pixels.begin(), image.pixels.end(), [](std::uint8_t p) { return p == 128; }));

  PhotometricOptions options = noiseless();
  options.vignetting = 0.2;
  renderer.expose(half, options, rng, image);
  EXPECT_EQ(image.at(0, 0), 102);  // 127.5 * (1 - 0.2)
  EXPECT_EQ(image.at(kWidth - 1, kHeight - 1), 102);
  EXPECT_GE(image.at(kWidth / 2, kHeight / 2), 127);

  options = noiseless();
  options.gain = 3.0;
  renderer.expose(half, options, rng, image);
  EXPECT_EQ(image.at(10, 10), 255);  // clamped

  options = noiseless();
  options.noise_sigma = 4.0;
  renderer.expose(half, options, rng, image);
  double sum = 0, sum2 = 0;
  int within_sigma = 0;
  for (std::uint8_t p : image.pixels) {
    sum += p;
    sum2 += static_cast<double>(p) * p;
    within_sigma += std::abs(p - 127.5) <= 4.0;
  }
  const double mean = sum / n, std = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 127.5, 0.05);
  EXPECT_NEAR(std, std::sqrt(16.0 + 1.0 / 12.0), 0.08);
  EXPECT_NEAR(static_cast<double>(within_sigma) / n, 0.68, 0.03);  // rounding widens the +-4 window a bit

  // The same rng state gives the same noise; another state other noise.
  std::mt19937_64 r1(5), r2(5), r3(6);
  Image8U i1, i2, i3;
  renderer.expose(half, options, r1, i1);
  renderer.expose(half, options, r2, i2);
  renderer.expose(half, options, r3, i3);
  EXPECT_EQ(i1.pixels, i2.pixels);
  EXPECT_NE(i1.pixels, i3.pixels);
}

TEST(Renderer, ExposeRejectsBadOptions) {
  const Renderer renderer(emptyRoom(), eurocCam0());
  const std::vector<float> half(static_cast<std::size_t>(kWidth) * kHeight, 0.5f);
  std::mt19937_64 rng(1);
  Image8U image;
  auto fieldOf = [&](const PhotometricOptions& options) -> std::string {
    try {
      renderer.expose(half, options, rng, image);
    } catch (const InputError& e) {
      return e.where().field;
    }
    return "";
  };
  PhotometricOptions o;
  o.noise_sigma = -1;
  EXPECT_EQ(fieldOf(o), "noise_sigma");
  o = {};
  o.gain = std::nan("");
  EXPECT_EQ(fieldOf(o), "gain");
  o = {};
  o.vignetting = 1.5;
  EXPECT_EQ(fieldOf(o), "vignetting");
  EXPECT_THROW(renderer.expose(std::vector<float>(10, 0.5f), PhotometricOptions{}, rng, image), std::invalid_argument);
}

TEST(Renderer, DeterministicAndThreadSafe) {
  const auto positions = figureEight(800);
  WorldOptions options;
  options.seed = 3;
  const Renderer renderer(World::build(positions, options), eurocCam0());
  const Renderer other(World::build(positions, options), eurocCam0());
  const SE3 A = poseAlong(positions, 50), B = poseAlong(positions, 450);
  const Rendered ra = render(renderer, A, PhotometricOptions{}), rb = render(renderer, B, PhotometricOptions{});
  EXPECT_EQ(ra.image.pixels, render(other, A, PhotometricOptions{}).image.pixels);  // same seed, same image
  Rendered ta, tb;
  std::thread t1([&] { ta = render(renderer, A, PhotometricOptions{}); });
  std::thread t2([&] { tb = render(renderer, B, PhotometricOptions{}); });
  t1.join();
  t2.join();
  EXPECT_EQ(ta.image.pixels, ra.image.pixels);
  EXPECT_EQ(tb.image.pixels, rb.image.pixels);
  EXPECT_EQ(ta.range, ra.range);
  options.seed = 4;
  const Renderer reseeded(World::build(positions, options), eurocCam0());
  const Rendered rc = render(reseeded, A, PhotometricOptions{});
  int differ = 0;
  for (std::size_t i = 0; i < rc.image.pixels.size(); ++i)
    differ += std::abs(rc.image.pixels[i] - ra.image.pixels[i]) > 10;
  EXPECT_GT(differ, static_cast<int>(rc.image.pixels.size() / 3));
}

/// A world the renderer knows nothing about: the plane z = 5 seen from below, radiance 0.25.
class PlaneWorld final : public World {
 public:
  bool cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double, RayHit& hit) const override {
    if (dir.z() <= 0.0) return false;
    hit.range = (5.0 - origin.z()) / dir.z();
    hit.radiance = 0.25f;
    return true;
  }
};

TEST(Renderer, AnyWorldWorksThroughCast) {
  const auto camera = eurocCam0();
  const Renderer renderer(std::make_shared<PlaneWorld>(), camera);
  const SE3 up = lookAlong(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.05, 0.0, 1.0));
  std::vector<float> radiance, range;
  renderer.renderRadiance(std::span<const SE3>(&up, 1), radiance, &range);
  for (int y = 0; y < kHeight; y += 11)
    for (int x = 0; x < kWidth; x += 11) {
      Eigen::Vector3d bearing;
      ASSERT_TRUE(camera->unproject(Eigen::Vector2d(x, y), bearing));
      const double truth = 4.0 / (up.rotation() * bearing.normalized()).z();
      const std::size_t i = static_cast<std::size_t>(y) * kWidth + x;
      EXPECT_NEAR(range[i], truth, 1e-4 * truth);
      EXPECT_FLOAT_EQ(radiance[i], 0.25f);
    }
  EXPECT_THROW(Renderer(nullptr, camera), std::invalid_argument);
}

}  // namespace
}  // namespace dlvins::sim
