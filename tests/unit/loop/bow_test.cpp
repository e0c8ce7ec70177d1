// BRIEF descriptors, the BoW vocabulary and its database, on simulator renders and synthetic data.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/loop/bow/bow.h"
#include "dlvins/sim/renderer.h"
#include "dlvins/sim/world.h"
#include "support/test_paths.h"
#include "unit/sim/render_test_scene.h"

namespace dlvins::loop {
namespace {

namespace fs = std::filesystem;
using sim::testing::figureEight;
using sim::testing::lookAlong;

// ---- scenes ----------------------------------------------------------------------------------

/// A simulated room (its own seed) seen through a small distortion-free pinhole camera.
class Scene {
 public:
  explicit Scene(std::uint64_t seed) : path_(figureEight(64)) {
    sim::WorldOptions options;
    options.seed = seed;
    camera_ = camera::makeCameraModel("pinhole-radtan", 480, 320, {300.0, 300.0, 239.5, 159.5, 0.0, 0.0, 0.0, 0.0});
    renderer_ = std::make_unique<sim::Renderer>(sim::World::build(path_, options), camera_);
  }
  /// Camera at path sample i looking along the path, turned by `yaw` [rad] and moved sideways by
  /// `side` [m].
  SE3 pose(std::size_t i, double yaw = 0.0, double side = 0.0) const {
    const Eigen::Vector3d forward = (path_[(i + 1) % path_.size()] - path_[i]).normalized();
    const Eigen::Vector3d turned = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * forward;
    const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(turned).normalized();
    return lookAlong(path_[i] + side * left, turned - 0.15 * Eigen::Vector3d::UnitZ());
  }
  Image8U render(const SE3& T_W_C, double noise_sigma = 0.0, std::uint64_t noise_seed = 1) const {
    std::vector<float> radiance;
    renderer_->renderRadiance(std::span<const SE3>(&T_W_C, 1), radiance, nullptr);
    sim::PhotometricOptions photometric;
    photometric.noise_sigma = noise_sigma;
    photometric.vignetting = 0.0;
    std::mt19937_64 rng(noise_seed);
    Image8U image;
    renderer_->expose(radiance, photometric, rng, image);
    return image;
  }
  std::size_t samples() const { return path_.size(); }

 private:
  std::vector<Eigen::Vector3d> path_;
  std::shared_ptr<const camera::CameraModel> camera_;
  std::unique_ptr<sim::Renderer> renderer_;
};

std::vector<BriefDescriptor> describe(const Image8U& image, int corners = 400) {
  static const BriefExtractor brief;
  std::vector<Eigen::Vector2d> px;
  std::vector<BriefDescriptor> d;
  brief.detectAndCompute(image, corners, px, d);
  return d;
}

/// A vocabulary trained on renders of a room (seed 5) that no test below queries.
const Vocabulary& trainedVocabulary() {
  static const Vocabulary v = [] {
    const Scene training(5);
    std::vector<std::vector<BriefDescriptor>> images;
    for (std::size_t i = 0; i < training.samples(); i += 2) {
      images.push_back(describe(training.render(training.pose(i), 1.5, i)));
      images.push_back(describe(training.render(training.pose(i, M_PI / 2), 1.5, i + 1000)));
    }
    return Vocabulary::train(images, 10, 4, 1);
  }();
  return v;
}

int naiveHamming(const BriefDescriptor& a, const BriefDescriptor& b) {
  int n = 0;
  for (int j = 0; j < 256; ++j) n += ((a[j / 64] >> (j % 64)) & 1) != ((b[j / 64] >> (j % 64)) & 1);
  return n;
}

BriefDescriptor randomDescriptor(std::mt19937_64& rng) { return {rng(), rng(), rng(), rng()}; }

/// `d` with `bits` distinct random bits flipped.
BriefDescriptor flip(BriefDescriptor d, int bits, std::mt19937_64& rng) {
  std::set<int> chosen;
  while (static_cast<int>(chosen.size()) < bits) chosen.insert(static_cast<int>(rng() % 256));
  for (const int j : chosen) d[j / 64] ^= std::uint64_t{1} << (j % 64);
  return d;
}

// ---- BRIEF -----------------------------------------------------------------------------------

TEST(Brief, HammingDistanceCountsDifferingBits) {
  std::mt19937_64 rng(3);
  const BriefDescriptor zero{}, ones{~0ull, ~0ull, ~0ull, ~0ull};
  EXPECT_EQ(hammingDistance(zero, ones), 256);
  EXPECT_EQ(hammingDistance(ones, ones), 0);
  for (int t = 0; t < 200; ++t) {
    const BriefDescriptor a = randomDescriptor(rng), b = randomDescriptor(rng);
    EXPECT_EQ(hammingDistance(a, b), naiveHamming(a, b));
    EXPECT_EQ(hammingDistance(a, flip(a, t % 257, rng)), t % 257);
  }
}

TEST(Brief, PatternIsFixedInsideThePatchAndSpreadLikeBriefGII) {
  const BriefExtractor a, b;
  ASSERT_EQ(a.pattern().size(), 256u);
  EXPECT_EQ(a.pattern(), b.pattern());
  const int r = a.options().patch_size / 2;
  double sum2 = 0.0;
  for (const auto& [p, q] : a.pattern()) {
    EXPECT_NE(p, q);
    for (const int v : {p.x(), p.y(), q.x(), q.y()}) {
      EXPECT_LE(std::abs(v), r);
      sum2 += v * v;
    }
  }
  // Coordinates ~ N(0, (S/5)^2), truncated at S/2 = 2.5 sigma (which trims the spread by ~5%).
  const double sigma = std::sqrt(sum2 / 1024.0), expected = a.options().patch_size / 5.0;
  EXPECT_NEAR(sigma, 0.95 * expected, 0.1 * expected);
  EXPECT_EQ(a.margin(), r + 6) << "patch radius + ceil(3 sigma) of the smoothing";
}

TEST(Brief, IntegerShiftGivesIdenticalDescriptorsAtShiftedPoints) {
  const Scene scene(21);
  const Image8U image = scene.render(scene.pose(3), 1.5);
  const int dx = 7, dy = -4;
  // The same content moved by (dx, dy); what enters from outside is other content.
  Image8U shifted = scene.render(scene.pose(40), 1.5);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const int sx = x - dx, sy = y - dy;
      if (sx >= 0 && sy >= 0 && sx < image.width && sy < image.height)
        shifted.pixels[static_cast<std::size_t>(y) * image.width + x] = image.at(sx, sy);
    }
  const BriefExtractor brief;
  std::vector<Eigen::Vector2d> px, px_shifted;
  std::vector<BriefDescriptor> d;
  brief.detectAndCompute(image, 300, px, d);
  ASSERT_GT(px.size(), 200u);
  for (const auto& p : px) px_shifted.push_back(p + Eigen::Vector2d(dx, dy));
  std::vector<BriefDescriptor> a, b;
  std::vector<bool> va, vb;
  brief.compute(image, px, a, va);
  brief.compute(shifted, px_shifted, b, vb);
  int compared = 0;
  for (std::size_t k = 0; k < px.size(); ++k) {
    EXPECT_TRUE(va[k]);
    const bool inside = px_shifted[k].x() >= brief.margin() && px_shifted[k].y() >= brief.margin() &&
                        px_shifted[k].x() <= image.width - 1 - brief.margin() &&
                        px_shifted[k].y() <= image.height - 1 - brief.margin();
    EXPECT_EQ(vb[k], inside);
    if (!vb[k]) continue;
    ++compared;
    EXPECT_EQ(a[k], b[k]) << "point " << px[k].transpose();
    EXPECT_EQ(a[k], d[k]) << "detectAndCompute describes like compute";
  }
  EXPECT_GT(compared, 150);
}

TEST(Brief, NoiseKeepsDescriptorsCloseWhileOtherPointsAreFar) {
  const Scene scene(22);
  const Image8U clean = scene.render(scene.pose(10), 0.0);
  const Image8U noisy = scene.render(scene.pose(10), 4.0, 77);
  const BriefExtractor brief;
  std::vector<Eigen::Vector2d> px;
  std::vector<BriefDescriptor> d;
  brief.detectAndCompute(clean, 300, px, d);
  ASSERT_GT(px.size(), 200u);
  std::vector<BriefDescriptor> dn;
  std::vector<bool> valid;
  brief.compute(noisy, px, dn, valid);
  double same = 0.0, other = 0.0;
  int worst_same = 0;
  for (std::size_t k = 0; k < px.size(); ++k) {
    const int h = hammingDistance(d[k], dn[k]);
    same += h;
    worst_same = std::max(worst_same, h);
    other += hammingDistance(d[k], dn[(k + px.size() / 2) % px.size()]);  // corners >= 10 px apart
  }
  same /= static_cast<double>(px.size());
  other /= static_cast<double>(px.size());
  EXPECT_LT(same, 20.0) << "4 grey levels of noise flip few comparisons after smoothing";
  EXPECT_NEAR(other, 128.0, 20.0) << "different points: about half the bits differ";
  EXPECT_LT(worst_same, 64);
}

TEST(Brief, BorderPointsAreInvalidWithZeroDescriptors) {
  const Scene scene(23);
  const Image8U image = scene.render(scene.pose(0), 1.5);
  const BriefExtractor brief;
  const double m = brief.margin(), w = image.width - 1, h = image.height - 1;
  const std::vector<Eigen::Vector2d> px = {{m, m},           {m - 1, 100},       {100, m - 0.6},     {w - m, h - m},
                                           {w - m + 1, 100}, {100, h - m + 0.6}, {std::nan(""), 50}, {100.4, 99.6}};
  std::vector<BriefDescriptor> d;
  std::vector<bool> valid;
  brief.compute(image, px, d, valid);
  const std::vector<bool> expected = {true, false, false, true, false, false, false, true};
  EXPECT_EQ(valid, expected);
  for (std::size_t k = 0; k < px.size(); ++k)
    if (!valid[k]) {
      EXPECT_EQ(d[k], BriefDescriptor{});
    }
  // (100.4, 99.6) rounds to pixel (100, 100).
  std::vector<BriefDescriptor> rounded;
  brief.compute(image, {{100.0, 100.0}}, rounded, valid);
  EXPECT_EQ(rounded[0], d[7]);
}

TEST(Brief, DetectAndComputeKeepsSpacingAndMargin) {
  const Scene scene(24);
  const Image8U image = scene.render(scene.pose(5), 1.5);
  BriefOptions options;
  options.corner_min_distance_px = 15.0;
  const BriefExtractor brief(options);
  std::vector<Eigen::Vector2d> px;
  std::vector<BriefDescriptor> d;
  brief.detectAndCompute(image, 150, px, d);
  ASSERT_EQ(px.size(), d.size());
  EXPECT_GT(px.size(), 100u);
  EXPECT_LE(px.size(), 150u);
  for (std::size_t i = 0; i < px.size(); ++i) {
    EXPECT_GE(std::min(px[i].x(), px[i].y()), brief.margin());
    EXPECT_LE(px[i].x(), image.width - 1 - brief.margin());
    EXPECT_LE(px[i].y(), image.height - 1 - brief.margin());
    for (std::size_t j = 0; j < i; ++j) EXPECT_GE((px[i] - px[j]).norm(), 15.0 - 1e-9);
  }
}

TEST(Brief, BadOptionsAndImagesAreInputErrors) {
  BriefOptions even;
  even.patch_size = 48;
  try {
    const BriefExtractor brief(even);
    FAIL() << "even patch size accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "loop.brief.patch_size");
  }
  Image8U colour;
  colour.width = 64;
  colour.height = 64;
  colour.channels = 3;
  colour.pixels.assign(64 * 64 * 3, 0);
  std::vector<BriefDescriptor> d;
  std::vector<bool> valid;
  const BriefExtractor brief;
  EXPECT_THROW(brief.compute(colour, {{32, 32}}, d, valid), InputError);
}

// ---- vocabulary ------------------------------------------------------------------------------

/// Synthetic binary data with a known two-level structure: k top prototypes, each with k children
/// 40 bits away; members are a child with 6 random bits flipped.
struct Planted {
  std::vector<std::vector<BriefDescriptor>> images;
  std::vector<std::vector<int>> cluster;  ///< ground-truth leaf cluster of each descriptor
};

Planted planted(int k, int images, int per_cluster_per_image, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<BriefDescriptor> leaves;
  for (int a = 0; a < k; ++a) {
    const BriefDescriptor top = randomDescriptor(rng);
    for (int b = 0; b < k; ++b) leaves.push_back(flip(top, 40, rng));
  }
  Planted p;
  for (int i = 0; i < images; ++i) {
    p.images.emplace_back();
    p.cluster.emplace_back();
    for (int c = 0; c < static_cast<int>(leaves.size()); ++c) {
      // Cluster c is in image i unless (c + i) % 4 == 0 (so words differ in document frequency);
      // cluster 0 is in every image.
      if (c != 0 && (c + i) % 4 == 0) continue;
      for (int m = 0; m < per_cluster_per_image; ++m) {
        p.images.back().push_back(flip(leaves[static_cast<std::size_t>(c)], 6, rng));
        p.cluster.back().push_back(c);
      }
    }
  }
  return p;
}

TEST(Vocabulary, HierarchicalKMajorityRecoversPlantedClustersAndIdf) {
  const int k = 4;
  const Planted data = planted(k, 8, 5, 11);
  const Vocabulary v = Vocabulary::train(data.images, k, 2, 3);
  EXPECT_EQ(v.k(), k);
  EXPECT_EQ(v.levels(), 2);
  EXPECT_EQ(v.descriptorType(), "brief256");
  ASSERT_EQ(v.words(), 16u);
  // Each planted cluster maps onto one word, different clusters onto different words.
  std::map<int, std::set<WordId>> words_of;
  std::map<WordId, std::set<int>> clusters_of;
  std::map<WordId, std::set<int>> images_of;
  for (std::size_t i = 0; i < data.images.size(); ++i)
    for (std::size_t j = 0; j < data.images[i].size(); ++j) {
      const WordId w = v.word(data.images[i][j]);
      words_of[data.cluster[i][j]].insert(w);
      clusters_of[w].insert(data.cluster[i][j]);
      images_of[w].insert(static_cast<int>(i));
    }
  for (const auto& [c, ws] : words_of) EXPECT_EQ(ws.size(), 1u) << "cluster " << c;
  for (const auto& [w, cs] : clusters_of) EXPECT_EQ(cs.size(), 1u) << "word " << w;
  // idf = ln(N / n): cluster 0 is in all 8 images (weight 0), the others in 6 of 8.
  for (const auto& [w, imgs] : images_of)
    EXPECT_NEAR(v.weight(w), std::log(8.0 / static_cast<double>(imgs.size())), 1e-6) << "word " << w;
  EXPECT_EQ(v.weight(*words_of[0].begin()), 0.0f);
  // Words' centres: the majority of members (6 bits of noise each) is the planted leaf itself or very near.
  for (std::size_t j = 0; j < data.images[0].size(); ++j)
    EXPECT_LT(hammingDistance(v.centre(v.word(data.images[0][j])), data.images[0][j]), 20);
}

TEST(Vocabulary, TrainingIsDeterministicAndBounded) {
  const Planted data = planted(5, 6, 4, 12);
  const Vocabulary a = Vocabulary::train(data.images, 5, 3, 7), b = Vocabulary::train(data.images, 5, 3, 7);
  EXPECT_TRUE(a == b);
  EXPECT_LE(a.words(), 125u);
  for (WordId w = 0; w < a.words(); ++w) EXPECT_LE(a.depth(a.wordNode(w)), 3);
  const Vocabulary& sim = trainedVocabulary();
  EXPECT_GT(sim.words(), 5000u) << "10^4 at most";
  EXPECT_LE(sim.words(), 10000u);
}

TEST(Vocabulary, BadTrainingInputIsAnInputError) {
  const Planted data = planted(4, 4, 3, 13);
  auto field = [](auto f) {
    try {
      f();
    } catch (const InputError& e) {
      return e.where().field;
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(field([&] { Vocabulary::train(data.images, 1, 3); }), "k");
  EXPECT_EQ(field([&] { Vocabulary::train(data.images, 10, 0); }), "levels");
  EXPECT_EQ(field([&] { Vocabulary::train({{}, {}}, 10, 3); }), "images");
}

TEST(Vocabulary, ScoreIsTheL1ScoreOfNormalizedVectors) {
  std::mt19937_64 rng(5);
  for (int t = 0; t < 50; ++t) {
    std::map<WordId, double> a, b;
    for (int i = 0; i < 30; ++i) a[static_cast<WordId>(rng() % 60)] += 1.0 + static_cast<double>(rng() % 100);
    for (int i = 0; i < 30; ++i) b[static_cast<WordId>(rng() % 60)] += 1.0 + static_cast<double>(rng() % 100);
    auto normalized = [](const std::map<WordId, double>& m) {
      double s = 0.0;
      for (const auto& e : m) s += e.second;
      BowVector v;
      for (const auto& [w, x] : m) v.words.emplace_back(w, static_cast<float>(x / s));
      return v;
    };
    const BowVector va = normalized(a), vb = normalized(b);
    // Dense 1 - 0.5 |a - b|_1 over the union of words.
    std::vector<double> da(60, 0.0), db(60, 0.0);
    for (const auto& [w, x] : va.words) da[w] = x;
    for (const auto& [w, x] : vb.words) db[w] = x;
    double l1 = 0.0;
    for (int w = 0; w < 60; ++w) l1 += std::abs(da[w] - db[w]);
    EXPECT_NEAR(Vocabulary::score(va, vb), 1.0 - 0.5 * l1, 1e-5);
    EXPECT_NEAR(Vocabulary::score(va, vb), Vocabulary::score(vb, va), 1e-12);
    EXPECT_NEAR(Vocabulary::score(va, va), 1.0, 1e-5);
  }
  EXPECT_EQ(Vocabulary::score(BowVector{}, BowVector{}), 0.0);
}

TEST(Vocabulary, SameImageSameWordsAndUnrelatedImagesScoreLow) {
  const Vocabulary& v = trainedVocabulary();
  const Scene scene(31);
  const std::vector<BriefDescriptor> d = describe(scene.render(scene.pose(12), 1.5, 1));
  BowVector a, b;
  FeatureVector fa, fb;
  v.transform(d, a, fa);
  v.transform(d, b, fb);
  ASSERT_FALSE(a.words.empty());
  EXPECT_EQ(a.words, b.words);
  EXPECT_EQ(fa, fb);
  double sum = 0.0;
  for (std::size_t i = 0; i < a.words.size(); ++i) {
    sum += a.words[i].second;
    EXPECT_GT(a.words[i].second, 0.0f);
    if (i > 0) {
      EXPECT_LT(a.words[i - 1].first, a.words[i].first);
    }
  }
  EXPECT_NEAR(sum, 1.0, 1e-5);
  EXPECT_NEAR(Vocabulary::score(a, a), 1.0, 1e-5);
  // The same view with other sensor noise: mostly the same words.
  BowVector renoised;
  v.transform(describe(scene.render(scene.pose(12), 1.5, 2)), renoised);
  // Another world altogether (other textures, other room).
  const Scene other(32);
  BowVector unrelated;
  v.transform(describe(other.render(other.pose(12), 1.5, 3)), unrelated);
  const double same = Vocabulary::score(a, renoised), different = Vocabulary::score(a, unrelated);
  EXPECT_GT(same, 0.3);
  EXPECT_LT(different, 0.15) << "the procedural textures share statistics: not 0";
  EXPECT_GT(same, 3.0 * different) << same << " vs " << different;
}

TEST(Vocabulary, DirectIndexGroupsFeaturesByTheirNodeUpTheTree) {
  const Vocabulary& v = trainedVocabulary();
  const Scene scene(33);
  const std::vector<BriefDescriptor> d = describe(scene.render(scene.pose(20), 1.5));
  BowVector bow;
  FeatureVector direct;
  v.transform(d, bow, direct, 2);  // levels 4 - 2: nodes at depth 2
  std::set<std::uint32_t> features;
  for (std::size_t i = 0; i < direct.size(); ++i) {
    if (i > 0) {
      EXPECT_LT(direct[i - 1].first, direct[i].first);
    }
    EXPECT_LE(v.depth(direct[i].first), 2);
    for (const std::uint32_t f : direct[i].second) {
      EXPECT_TRUE(features.insert(f).second) << "each feature once";
      // The node is the ancestor at depth 2 of the feature's word (or the word itself when shallower).
      std::uint32_t n = v.wordNode(v.word(d[f]));
      while (v.depth(n) > 2) n = v.parent(n);
      EXPECT_EQ(n, direct[i].first);
    }
  }
  std::size_t weighted = 0;  // features whose word has a non-zero weight
  for (const auto& x : d) weighted += v.weight(v.word(x)) > 0.0f;
  EXPECT_EQ(features.size(), weighted);
  FeatureVector root;
  v.transform(d, bow, root, 4);
  ASSERT_EQ(root.size(), 1u);
  EXPECT_EQ(root[0].first, 0u);
}

/// `count` places of a room never used in training, each seen from a base pose and from a nearby
/// pose (15 cm sideways, turned 4 degrees).
struct Places {
  std::vector<BowVector> base, nearby;
};

const Places& places() {
  static const Places p = [] {
    const Vocabulary& v = trainedVocabulary();
    const Scene scene(34);
    Places out;
    for (std::size_t i = 0; i < scene.samples(); i += 8) {
      out.base.emplace_back();
      out.nearby.emplace_back();
      v.transform(describe(scene.render(scene.pose(i), 1.5, i)), out.base.back());
      v.transform(describe(scene.render(scene.pose(i, 4.0 * M_PI / 180.0, 0.15), 1.5, i + 1)), out.nearby.back());
    }
    return out;
  }();
  return p;
}

TEST(Vocabulary, NearbyViewsOfAPlaceScoreHigherThanOtherPlaces) {
  const Places& p = places();
  ASSERT_EQ(p.base.size(), 8u);
  for (std::size_t i = 0; i < p.base.size(); ++i) {
    const double same = Vocabulary::score(p.nearby[i], p.base[i]);
    for (std::size_t j = 0; j < p.base.size(); ++j)
      if (j != i) {
        EXPECT_GT(same, 1.5 * Vocabulary::score(p.nearby[i], p.base[j])) << "place " << i << " vs " << j;
      }
  }
}

TEST(Vocabulary, SaveLoadRoundTripIsIdentical) {
  const Vocabulary& v = trainedVocabulary();
  const auto dir = testing::makeTempDir("bow_roundtrip");
  v.save(dir / "a.dlvbow");
  const Vocabulary loaded = Vocabulary::load(dir / "a.dlvbow");
  EXPECT_TRUE(loaded == v);
  EXPECT_EQ(loaded.k(), v.k());
  EXPECT_EQ(loaded.levels(), v.levels());
  EXPECT_EQ(loaded.words(), v.words());
  const Scene scene(35);
  const std::vector<BriefDescriptor> d = describe(scene.render(scene.pose(7), 1.5));
  BowVector a, b;
  FeatureVector fa, fb;
  v.transform(d, a, fa);
  loaded.transform(d, b, fb);
  EXPECT_EQ(a.words, b.words);
  EXPECT_EQ(fa, fb);
  loaded.save(dir / "b.dlvbow");
  std::ifstream fa_in(dir / "a.dlvbow", std::ios::binary), fb_in(dir / "b.dlvbow", std::ios::binary);
  const std::string bytes_a((std::istreambuf_iterator<char>(fa_in)), {}),
      bytes_b((std::istreambuf_iterator<char>(fb_in)), {});
  EXPECT_EQ(bytes_a, bytes_b);
  EXPECT_EQ(bytes_a.size(), 8 + 4 + 1 + 8 + 4 * 5 + (v.nodes() - 1) * 36 + v.words() * 4 + 8);
}

TEST(Vocabulary, BadFilesAreInputErrorsNamingFileAndProblem) {
  const Vocabulary v = Vocabulary::train(planted(4, 4, 3, 14).images, 4, 2);
  const auto dir = testing::makeTempDir("bow_bad");
  const fs::path good = dir / "good.dlvbow";
  v.save(good);
  std::ifstream in(good, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream(dir / name, std::ios::binary) << content;
    return dir / name;
  };
  auto expectError = [](const fs::path& file, const std::string& field, const std::string& says) {
    try {
      (void)Vocabulary::load(file);
      ADD_FAILURE() << file << " loaded";
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().file, file.string());
      EXPECT_EQ(e.where().field, field) << e.what();
      EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  expectError(write("truncated.dlvbow", bytes.substr(0, bytes.size() / 2)), "size", "truncated");
  expectError(write("header_only.dlvbow", bytes.substr(0, 10)), "size", "truncated");
  expectError(write("empty.dlvbow", ""), "size", "truncated");
  std::string magic = bytes;
  magic[0] = 'X';
  expectError(write("magic.dlvbow", magic), "magic", "magic");
  std::string version = bytes;
  version[8] = 2;
  expectError(write("version.dlvbow", version), "version", "version 2");
  std::string orb = bytes;  // "brief256" -> "orbbb256"
  orb.replace(13, 3, "orb");
  expectError(write("orb.dlvbow", orb), "descriptor_type", "orbef256");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x10);
  expectError(write("flipped.dlvbow", flipped), "checksum", "corrupt");
  expectError(write("trailing.dlvbow", bytes + "x"), "size", "oversized");
  expectError(dir / "missing.dlvbow", "vocabulary", "cannot open");
  EXPECT_TRUE(Vocabulary::load(good) == v);
}

TEST(Vocabulary, DefaultVocabularyIsFoundInTheFirstRootHoldingIt) {
  const auto dir = testing::makeTempDir("bow_roots");
  EXPECT_FALSE(findDefaultVocabulary({dir / "a", dir / "b"}));
  testing::writeFile(dir / "b" / kDefaultVocabularyFile, "x");
  testing::writeFile(dir / "c" / kDefaultVocabularyFile, "x");
  EXPECT_EQ(findDefaultVocabulary({dir / "a", dir / "b", dir / "c"}), dir / "b" / kDefaultVocabularyFile);
}

// ---- database --------------------------------------------------------------------------------

TEST(BowDatabase, QueryFindsThePlaceFirstWithExactScoresAndRespectsBefore) {
  const Vocabulary& v = trainedVocabulary();
  const Places& p = places();
  BowDatabase db(v);
  for (std::size_t i = 0; i < p.base.size(); ++i) db.add(10 * i + 5, p.base[i]);
  EXPECT_EQ(db.size(), p.base.size());
  EXPECT_THROW(db.add(5, p.base[0]), std::invalid_argument);
  for (std::size_t i = 0; i < p.base.size(); ++i) {
    const auto all = db.query(p.nearby[i], 100, ~std::uint64_t{0});
    ASSERT_FALSE(all.empty());
    EXPECT_EQ(all[0].entry, 10 * i + 5) << "place " << i;
    for (std::size_t r = 0; r < all.size(); ++r) {
      const std::size_t j = (all[r].entry - 5) / 10;
      EXPECT_NEAR(all[r].score, Vocabulary::score(p.nearby[i], p.base[j]), 1e-9);
      if (r > 0) {
        EXPECT_GE(all[r - 1].score, all[r].score);
      }
    }
    const auto top2 = db.query(p.nearby[i], 2, ~std::uint64_t{0});
    ASSERT_EQ(top2.size(), std::min<std::size_t>(2, all.size()));
    EXPECT_EQ(top2[0].entry, all[0].entry);
    // Only entries before place i's: its own entry is excluded.
    const auto older = db.query(p.nearby[i], 100, 10 * i + 5);
    EXPECT_LE(older.size(), i);
    for (const auto& r : older) EXPECT_LT(r.entry, 10 * i + 5);
  }
  EXPECT_TRUE(db.query(p.nearby[3], 5, 0).empty());
  EXPECT_TRUE(db.query(BowVector{}, 5, ~std::uint64_t{0}).empty());
}

}  // namespace
}  // namespace dlvins::loop
