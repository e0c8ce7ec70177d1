#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/sim/box_world.h"
#include "dlvins/sim/texture.h"
#include "dlvins/sim/world.h"
#include "support/test_paths.h"
#include "unit/sim/render_test_scene.h"

namespace dlvins::sim {
namespace {

using testing::figureEight;

const BoxWorld& asBoxWorld(const World& world) {
  const auto* box = dynamic_cast<const BoxWorld*>(&world);
  if (!box) throw std::runtime_error("World::build did not make a BoxWorld");
  return *box;
}

/// Distance from p to the solid box [lo, hi] (0 inside).
double distanceToBox(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return (lo - p).cwiseMax(p - hi).cwiseMax(0.0).norm();
}

/// Roughly uniform unit vectors (Fibonacci sphere).
std::vector<Eigen::Vector3d> sphereDirections(int n) {
  std::vector<Eigen::Vector3d> dirs;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n;
    const double r = std::sqrt(1.0 - z * z);
    dirs.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return dirs;
}

/// A second kind of path: a long wandering line, to size worlds from a different box.
std::vector<Eigen::Vector3d> wanderingLine(int n, double length) {
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / (n - 1);
    positions.emplace_back(length * s, 1.2 * std::sin(6.0 * s), 1.0 + 0.5 * std::sin(11.0 * s));
  }
  return positions;
}

TEST(World, NamesAreRoomAndHall) { EXPECT_EQ(World::names(), (std::vector<std::string>{"room", "hall"})); }

TEST(World, UnknownNameIsInputErrorOnWorldFieldListingNames) {
  WorldOptions options;
  options.name = "castle";
  try {
    World::build(figureEight(100), options);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "--world");
    EXPECT_NE(e.detail().find("castle"), std::string::npos);
    for (const std::string& name : World::names()) EXPECT_NE(e.detail().find(name), std::string::npos) << e.what();
  }
}

TEST(World, BadClearanceOrPositionsAreInputErrors) {
  WorldOptions options;
  options.clearance_m = -1.0;
  EXPECT_THROW(World::build(figureEight(100), options), InputError);
  options.clearance_m = std::nan("");
  EXPECT_THROW(World::build(figureEight(100), options), InputError);
  options.clearance_m = 0.6;
  EXPECT_THROW(World::build({}, options), InputError);
  std::vector<Eigen::Vector3d> bad = figureEight(10);
  bad[3].x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(World::build(bad, options), InputError);
}

TEST(World, MissingTexturesFolderIsInputErrorNamingIt) {
  WorldOptions options;
  options.textures_dir = (dlvins::testing::makeTempDir("sim_missing") / "does_not_exist").string();
  try {
    World::build(figureEight(100), options);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, options.textures_dir);
    EXPECT_EQ(e.where().field, "textures_dir");
  }
}

TEST(World, TexturesFolderWithoutImagesIsInputErrorNamingIt) {
  const std::filesystem::path dir = dlvins::testing::makeTempDir("sim_empty_textures");
  dlvins::testing::writeFile(dir / "notes.txt", "not an image\n");
  WorldOptions options;
  options.textures_dir = dir.string();
  try {
    World::build(figureEight(100), options);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, dir.string());
    EXPECT_EQ(e.where().field, "textures_dir");
  }
}

TEST(World, UndecodableTextureImageIsInputErrorNamingTheFile) {
  const std::filesystem::path dir = dlvins::testing::makeTempDir("sim_bad_textures");
  const std::filesystem::path file = dlvins::testing::writeFile(dir / "broken.png", "this is not a png");
  WorldOptions options;
  options.textures_dir = dir.string();
  try {
    World::build(figureEight(100), options);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, file.string());
  }
}

/// Walls, floor and ceiling lie at clearance + [min, max] beyond the trajectory's box.
void expectRoomAroundBox(const std::vector<Eigen::Vector3d>& positions, const WorldOptions& options, double wall_min,
                         double wall_max, double ceiling_min, double ceiling_max) {
  const std::shared_ptr<const World> world = World::build(positions, options);
  const BoxWorldLayout& layout = asBoxWorld(*world).layout();
  Eigen::Vector3d lo = positions.front(), hi = positions.front();
  for (const Eigen::Vector3d& p : positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double c = options.clearance_m;
  for (int a = 0; a < 2; ++a) {
    EXPECT_GE(lo[a] - layout.room_lo[a], c + wall_min - 1e-9) << options.name << " axis " << a;
    EXPECT_LE(lo[a] - layout.room_lo[a], c + wall_max + 1e-9) << options.name << " axis " << a;
    EXPECT_GE(layout.room_hi[a] - hi[a], c + wall_min - 1e-9) << options.name << " axis " << a;
    EXPECT_LE(layout.room_hi[a] - hi[a], c + wall_max + 1e-9) << options.name << " axis " << a;
  }
  EXPECT_GE(lo.z() - layout.room_lo.z(), c + 1.5 - 1e-9);
  EXPECT_LE(lo.z() - layout.room_lo.z(), c + 3.0 + 1e-9);
  EXPECT_GE(layout.room_hi.z() - hi.z(), c + ceiling_min - 1e-9);
  EXPECT_LE(layout.room_hi.z() - hi.z(), c + ceiling_max + 1e-9);
}

TEST(World, RoomWallsAreOneAndAHalfToThreeMetresBeyondTheBoxPlusClearance) {
  WorldOptions options;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    options.seed = seed;
    expectRoomAroundBox(figureEight(2000), options, 1.5, 3.0, 1.5, 3.0);
    expectRoomAroundBox(wanderingLine(2000, 15.0), options, 1.5, 3.0, 1.5, 3.0);
  }
}

TEST(World, HallIsLargerAndTallerThanRoom) {
  WorldOptions options;
  options.name = "hall";
  expectRoomAroundBox(figureEight(2000), options, 5.0, 9.0, 5.0, 8.0);
  const auto positions = figureEight(2000);
  const BoxWorldLayout hall = asBoxWorld(*World::build(positions, options)).layout();
  options.name = "room";
  const BoxWorldLayout room = asBoxWorld(*World::build(positions, options)).layout();
  const Eigen::Vector3d hall_size = hall.room_hi - hall.room_lo, room_size = room.room_hi - room.room_lo;
  EXPECT_GT(hall_size.x(), room_size.x() + 5.0);
  EXPECT_GT(hall_size.y(), room_size.y() + 5.0);
  EXPECT_GT(hall_size.z(), room_size.z() + 2.0);
}

/// Distinct obstacles (pillar segments share their footprint and count once); pillars are those
/// reaching from floor to ceiling.
int obstacleCount(const BoxWorldLayout& layout, bool pillars_only) {
  struct Footprint {
    Eigen::Vector4d xy;
    double z_lo, z_hi;
  };
  std::vector<Footprint> seen;
  for (const Block& b : layout.blocks) {
    const Eigen::Vector4d xy(b.lo.x(), b.lo.y(), b.hi.x(), b.hi.y());
    auto it = std::find_if(seen.begin(), seen.end(), [&](const Footprint& f) { return f.xy == xy; });
    if (it == seen.end()) {
      seen.push_back({xy, b.lo.z(), b.hi.z()});
    } else {
      it->z_lo = std::min(it->z_lo, b.lo.z());
      it->z_hi = std::max(it->z_hi, b.hi.z());
    }
  }
  int count = 0;
  for (const Footprint& f : seen) {
    const bool pillar = f.z_lo <= layout.room_lo.z() + 1e-9 && f.z_hi >= layout.room_hi.z() - 1e-9;
    if (!pillars_only || pillar) ++count;
  }
  return count;
}

TEST(World, HasObstaclesAndHallHasMorePillars) {
  const auto positions = figureEight(2000);
  WorldOptions options;
  const BoxWorldLayout room = asBoxWorld(*World::build(positions, options)).layout();
  options.name = "hall";
  const BoxWorldLayout hall = asBoxWorld(*World::build(positions, options)).layout();
  EXPECT_GE(obstacleCount(room, false), 15);
  EXPECT_GE(obstacleCount(hall, false), 30);
  EXPECT_GT(obstacleCount(hall, true), obstacleCount(room, true));
  // Some obstacles stand near the flight path, not only at the walls: parallax.
  int near = 0;
  for (const Block& b : room.blocks) {
    double d = 1e9;
    for (std::size_t i = 0; i < positions.size(); i += 10) d = std::min(d, distanceToBox(positions[i], b.lo, b.hi));
    if (d < 2.0) ++near;
  }
  EXPECT_GE(near, 3);
}

/// Exact check on the layout: every block and wall keeps its distance from every position.
void expectClearanceExact(const std::vector<Eigen::Vector3d>& positions, const WorldOptions& options) {
  const BoxWorldLayout layout = asBoxWorld(*World::build(positions, options)).layout();
  double closest = 1e9;
  for (const Eigen::Vector3d& p : positions) {
    for (const Block& b : layout.blocks) closest = std::min(closest, distanceToBox(p, b.lo, b.hi));
    closest = std::min(closest, (p - layout.room_lo).minCoeff());
    closest = std::min(closest, (layout.room_hi - p).minCoeff());
  }
  EXPECT_GE(closest, options.clearance_m) << options.name << " seed " << options.seed;
}

TEST(World, NoSurfaceWithinClearanceOfAnyPositionExact) {
  WorldOptions options;
  for (const char* name : {"room", "hall"}) {
    options.name = name;
    for (std::uint64_t seed : {1u, 99u}) {
      options.seed = seed;
      options.clearance_m = 0.6;
      expectClearanceExact(figureEight(3000), options);
      expectClearanceExact(wanderingLine(3000, 12.0), options);
      options.clearance_m = 1.2;
      expectClearanceExact(figureEight(3000), options);
    }
  }
}

TEST(World, RaysFromEveryPositionFindNoSurfaceWithinClearance) {
  const std::vector<Eigen::Vector3d> dirs = sphereDirections(200);
  for (const char* name : {"room", "hall"}) {
    WorldOptions options;
    options.name = name;
    const std::vector<Eigen::Vector3d> positions = figureEight(3000);
    const std::shared_ptr<const World> world = World::build(positions, options);
    double closest = 1e9;
    int misses = 0;
    for (std::size_t i = 0; i < positions.size(); ++i) {
      // All positions with a rotating subset of directions, and every 50th with all of them.
      const std::size_t step = i % 50 == 0 ? 1 : 17;
      for (std::size_t k = i % step; k < dirs.size(); k += step) {
        RayHit hit;
        if (!world->cast(positions[i], dirs[k], 0.0, hit)) {
          ++misses;
          continue;
        }
        closest = std::min(closest, hit.range);
      }
    }
    EXPECT_EQ(misses, 0) << name << ": rays from inside the room always hit";
    EXPECT_GE(closest, options.clearance_m) << name;
    EXPECT_LT(closest, 3.0) << name << ": the world should not be empty around the path";
  }
}

TEST(World, DeterministicForASeedAndDifferentAcrossSeeds) {
  const auto positions = figureEight(1000);
  WorldOptions options;
  options.seed = 5;
  const auto a = World::build(positions, options);
  const auto b = World::build(positions, options);
  options.seed = 6;
  const auto c = World::build(positions, options);
  const BoxWorldLayout& la = asBoxWorld(*a).layout();
  const BoxWorldLayout& lb = asBoxWorld(*b).layout();
  const BoxWorldLayout& lc = asBoxWorld(*c).layout();
  ASSERT_EQ(la.blocks.size(), lb.blocks.size());
  for (std::size_t i = 0; i < la.blocks.size(); ++i) {
    EXPECT_EQ(la.blocks[i].lo, lb.blocks[i].lo);
    EXPECT_EQ(la.blocks[i].hi, lb.blocks[i].hi);
  }
  EXPECT_TRUE(la.room_lo != lc.room_lo || la.blocks.size() != lc.blocks.size() || la.blocks[0].lo != lc.blocks[0].lo);
  // Same radiance along the same rays for the same seed; clearly different for another seed.
  const std::vector<Eigen::Vector3d> dirs = sphereDirections(500);
  int differ = 0;
  for (const Eigen::Vector3d& d : dirs) {
    RayHit ha, hb, hc;
    ASSERT_TRUE(a->cast(positions[0], d, 0.002, ha));
    ASSERT_TRUE(b->cast(positions[0], d, 0.002, hb));
    ASSERT_TRUE(c->cast(positions[0], d, 0.002, hc));
    EXPECT_EQ(ha.range, hb.range);
    EXPECT_EQ(ha.radiance, hb.radiance);
    if (std::abs(ha.radiance - hc.radiance) > 0.02f) ++differ;
  }
  EXPECT_GT(differ, 250);
}

/// A hand-made world: room [-5, 5] x [-4, 4] x [0, 3] with one block at x in [2, 3].
std::shared_ptr<const BoxWorld> handMadeWorld() {
  BoxWorldLayout layout;
  layout.room_lo = Eigen::Vector3d(-5, -4, 0);
  layout.room_hi = Eigen::Vector3d(5, 4, 3);
  Block block;
  block.lo = Eigen::Vector3d(2, -0.5, 0);
  block.hi = Eigen::Vector3d(3, 0.5, 1.5);
  layout.blocks.push_back(block);
  std::vector<Texture> textures;
  textures.push_back(Texture::procedural(3, 8));
  return std::make_shared<BoxWorld>(layout, std::move(textures));
}

TEST(World, CastRangeIsTheAnalyticDistance) {
  const auto world = handMadeWorld();
  const Eigen::Vector3d origin(-1.0, 0.5, 1.2);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  int wall_rays = 0;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d d = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    // Independent truth: the nearest of the room's exit planes and the block's entry.
    double truth = 1e9;
    for (int a = 0; a < 3; ++a) {
      if (d[a] > 0) truth = std::min(truth, (world->layout().room_hi[a] - origin[a]) / d[a]);
      if (d[a] < 0) truth = std::min(truth, (world->layout().room_lo[a] - origin[a]) / d[a]);
    }
    const Block& b = world->layout().blocks[0];
    double t_in = -1e9, t_out = 1e9;
    for (int a = 0; a < 3; ++a) {
      const double t0 = (b.lo[a] - origin[a]) / d[a], t1 = (b.hi[a] - origin[a]) / d[a];
      t_in = std::max(t_in, std::min(t0, t1));
      t_out = std::min(t_out, std::max(t0, t1));
    }
    const bool hits_block = t_in <= t_out && t_in > 0 && t_in < truth;
    if (hits_block)
      truth = t_in;
    else
      ++wall_rays;
    RayHit hit;
    ASSERT_TRUE(world->cast(origin, d, 0.0, hit));
    EXPECT_NEAR(hit.range, truth, 1e-9 * truth + 1e-12);
    EXPECT_GE(hit.radiance, 0.0f);
    EXPECT_LE(hit.radiance, 1.0f);
  }
  EXPECT_GT(wall_rays, 1500);
  // Straight at the block's -x face from 3 m: 3 m; straight down: the height; straight up.
  RayHit hit;
  ASSERT_TRUE(world->cast(Eigen::Vector3d(-1, 0, 1), Eigen::Vector3d::UnitX(), 0.0, hit));
  EXPECT_NEAR(hit.range, 3.0, 1e-12);
  ASSERT_TRUE(world->cast(origin, -Eigen::Vector3d::UnitZ(), 0.0, hit));
  EXPECT_NEAR(hit.range, 1.2, 1e-12);
  ASSERT_TRUE(world->cast(origin, Eigen::Vector3d::UnitZ(), 0.0, hit));
  EXPECT_NEAR(hit.range, 1.8, 1e-12);
}

TEST(Texture, ProceduralIsDeterministicAndSeedDependent) {
  const Texture a = Texture::procedural(11, 9), b = Texture::procedural(11, 9), c = Texture::procedural(12, 9);
  int mismatches = 0, differ = 0, n = 0;
  for (int y = 0; y < 512; y += 3)
    for (int x = 0; x < 512; x += 3) {
      mismatches += a.texel(0, x, y) != b.texel(0, x, y);
      differ += std::abs(a.texel(0, x, y) - c.texel(0, x, y)) > 0.05f;
      ++n;
    }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(differ, n / 2);
}

TEST(Texture, HasContrastAtEveryScale) {
  // Corners at all distances: every mip level down to 32 x 32 texels (40 cm texels, seen by a
  // pixel ~150 m away) still has structure.
  const Texture t = Texture::procedural(5, 11);
  for (int level = 0; level <= 6; ++level) {
    const int size = 2048 >> level;
    double sum = 0, sum2 = 0, grad = 0;
    int n = 0;
    const int step = std::max(1, size / 256);
    for (int y = 0; y < size; y += step)
      for (int x = 0; x < size; x += step) {
        const double v = t.texel(level, x, y);
        sum += v;
        sum2 += v * v;
        grad += std::abs(t.texel(level, x + 1, y) - v) + std::abs(t.texel(level, x, y + 1) - v);
        ++n;
      }
    const double std = std::sqrt(sum2 / n - (sum / n) * (sum / n));
    EXPECT_GT(std, 0.05) << "level " << level;
    EXPECT_GT(grad / n, level == 0 ? 0.01 : 0.03) << "level " << level;
  }
}

TEST(Texture, MipLevelsAverageTheLevelBelowAndTheMean) {
  const Texture t = Texture::procedural(9, 8);
  ASSERT_EQ(t.levels(), 9);
  for (int level = 1; level < t.levels(); ++level) {
    const int size = 256 >> level;
    for (int y = 0; y < size; y += 5)
      for (int x = 0; x < size; x += 5) {
        const double avg = 0.25 * (t.texel(level - 1, 2 * x, 2 * y) + t.texel(level - 1, 2 * x + 1, 2 * y) +
                                   t.texel(level - 1, 2 * x, 2 * y + 1) + t.texel(level - 1, 2 * x + 1, 2 * y + 1));
        EXPECT_NEAR(t.texel(level, x, y), avg, 0.5 / 255 + 1e-6);
      }
  }
  double sum = 0;
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x) sum += t.texel(0, x, y);
  EXPECT_NEAR(t.mean(), sum / (256 * 256), 2.0 / 255);
}

TEST(Texture, SampleIsBilinearAtLevelZeroWrapsAndBatchMatchesExactly) {
  const Texture t = Texture::procedural(4, 7);  // 128 x 128
  // Point sampling at a texel centre returns the texel; halfway between two, their mean.
  EXPECT_FLOAT_EQ(t.sample(10.5f, 20.5f, 0.0f), t.texel(0, 10, 20));
  EXPECT_NEAR(t.sample(11.0f, 20.5f, 0.0f), 0.5f * (t.texel(0, 10, 20) + t.texel(0, 11, 20)), 1e-6);
  EXPECT_NEAR(t.sample(10.5f + 128.0f, 20.5f - 256.0f, 0.5f), t.texel(0, 10, 20), 1e-6);
  // A huge footprint gives the mean.
  EXPECT_NEAR(t.sample(3.0f, 7.0f, 1e6f), t.mean(), 1.0 / 255);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<float> coord(-1000.0f, 1000.0f), lod(-1.0f, 9.0f);
  std::vector<float> u(1003), v(1003), fp(1003), out(1003);
  for (std::size_t i = 0; i < u.size(); ++i) {
    u[i] = coord(rng);
    v[i] = coord(rng);
    const float l = lod(rng);
    fp[i] = l < 0 ? (i % 2 ? 0.0f : -1.0f) : std::exp2(l);
  }
  t.sampleBatch(u.data(), v.data(), fp.data(), static_cast<int>(u.size()), out.data());
  for (std::size_t i = 0; i < u.size(); ++i) {
    EXPECT_EQ(out[i], t.sample(u[i], v[i], fp[i])) << i;
    EXPECT_GE(out[i], 0.0f);
    EXPECT_LE(out[i], 1.0f);
  }
}

TEST(Texture, FromImageResamplesAndRejectsBadSizes) {
  Image8U image;
  image.width = 40;
  image.height = 20;
  image.pixels.resize(800);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 40; ++x) image.pixels[static_cast<std::size_t>(y) * 40 + x] = static_cast<std::uint8_t>(x * 5);
  const Texture t = Texture::fromImage(image, 64, 32);
  EXPECT_EQ(t.width(), 64);
  EXPECT_EQ(t.height(), 32);
  // Texel centre x + 0.5 maps to image x' = (x + 0.5) * 40 / 64 - 0.5; value 5 x'.
  for (int x = 2; x < 60; x += 7) EXPECT_NEAR(t.texel(0, x, 10) * 255.0, 5.0 * ((x + 0.5) * 40.0 / 64.0 - 0.5), 0.6);
  EXPECT_THROW(Texture::fromImage(image, 60, 32), std::invalid_argument);
  EXPECT_THROW(Texture(3, 4, std::vector<float>(12, 0.5f)), std::invalid_argument);
  EXPECT_THROW(Texture::procedural(1, 12), std::invalid_argument);
}

TEST(World, RealPhotoTexturesFromAFolder) {
  DLVINS_REQUIRE_SHARED();
  const std::filesystem::path dir = dlvins::testing::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data";
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir;
  WorldOptions options;
  options.textures_dir = dir.string();
  const auto world = World::build(figureEight(500), options);
  const BoxWorld& box = asBoxWorld(*world);
  ASSERT_EQ(box.textures().size(), 8u);
  for (const Texture& t : box.textures()) {
    EXPECT_EQ(t.width(), 1024);
    EXPECT_EQ(t.height(), 512);
    EXPECT_GT(t.mean(), 0.05f);
    EXPECT_LT(t.mean(), 0.95f);
  }
  // Deterministic choice of photos for a seed.
  const auto again = World::build(figureEight(500), options);
  for (std::size_t k = 0; k < 8; ++k)
    EXPECT_EQ(box.textures()[k].texel(0, 100, 100), asBoxWorld(*again).textures()[k].texel(0, 100, 100));
}

}  // namespace
}  // namespace dlvins::sim
