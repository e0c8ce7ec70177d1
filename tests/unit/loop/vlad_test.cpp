// VLAD as AnyLoc aggregates (hard cosine assignment, residuals of normalized features, intra- and
// L2-normalization) on hand-computed and generated examples, the cosine k-means on separated
// clusters, AnyLoc's shipped ViT-G/14 centres, our file format, and retrieval against a
// brute-force reference.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <random>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/dinov2.h"
#include "dlvins/io/image_io.h"
#include "dlvins/loop/vlad/vlad.h"
#include "dlvins/loop/vlad/vlad_training.h"
#include "support/test_paths.h"

namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;
using dlvins::InputError;
using dlvins::loop::VladDatabase;
using dlvins::loop::VladVocabulary;
using ::testing::HasSubstr;

double norm(const std::vector<float>& v) {
  double s = 0.0;
  for (float x : v) s += static_cast<double>(x) * x;
  return std::sqrt(s);
}

std::vector<float> unit(std::vector<float> v) {
  const double n = norm(v);
  for (auto& x : v) x = static_cast<float>(x / n);
  return v;
}

std::vector<float> randomUnit(std::mt19937& rng, int dim) {
  std::normal_distribution<float> g;
  std::vector<float> v(static_cast<std::size_t>(dim));
  for (auto& x : v) x = g(rng);
  return unit(v);
}

TEST(Vlad, HandComputedTinyExample) {
  // Centres as AnyLoc stores them (means of unit features, not unit): c0 along x, c1 along y;
  // c2 (along -y) is chosen by no feature.
  const VladVocabulary v({0.5f, 0, 0, 0, 0.5f, 0, 0, -0.7f, 0}, 3, 3);
  // f1 (1,0,0) and f2 = 3 * (0.8,0.6,0) go to c0; f3 (0,1,0) and f4 = 2 * (0,0.6,0.8) to c1 (largest
  // cosine). Residuals of the normalized features: c0 (0.5,0,0) + (0.3,0.6,0) = (0.8,0.6,0), norm 1;
  // c1 (0,0.5,0) + (0,0.1,0.8) = (0,0.6,0.8), norm 1; c2 none: zeros. Then / sqrt(2).
  const std::vector<float> f = {1, 0, 0, 2.4f, 1.8f, 0, 0, 1, 0, 0, 1.2f, 1.6f};
  EXPECT_EQ(v.assign(&f[3]), 0);
  EXPECT_EQ(v.assign(&f[9]), 1);
  const auto d = v.aggregate(f.data(), 4);
  const double s = 1.0 / std::sqrt(2.0);
  const std::vector<double> expected = {0.8 * s, 0.6 * s, 0, 0, 0.6 * s, 0.8 * s, 0, 0, 0};
  ASSERT_EQ(d.size(), 9u);
  for (std::size_t i = 0; i < 9; ++i) EXPECT_NEAR(d[i], expected[i], 1e-6) << i;
}

TEST(Vlad, BlocksAreIntraNormalizedResidualSumsOfTheGeneratingCentres) {
  std::mt19937 rng(7);
  const int k = 6, dim = 24, per = 20;
  std::vector<std::vector<float>> dirs;
  std::vector<float> centres;
  for (int c = 0; c < k; ++c) {
    dirs.push_back(randomUnit(rng, dim));
    for (float x : dirs.back()) centres.push_back(0.8f * x);  // a mean of unit features is shorter
  }
  const VladVocabulary v(centres, k, dim);
  // Features near centres 0..4 (centre 5 gets none), scaled arbitrarily; labels known by construction.
  std::vector<float> f;
  std::vector<int> label;
  std::normal_distribution<float> noise(0.0f, 0.05f);
  std::uniform_real_distribution<float> scale(0.5f, 4.0f);
  for (int c = 0; c < k - 1; ++c)
    for (int i = 0; i < per; ++i) {
      const float s = scale(rng);
      for (int j = 0; j < dim; ++j)
        f.push_back(s * (dirs[static_cast<std::size_t>(c)][static_cast<std::size_t>(j)] + noise(rng)));
      label.push_back(c);
    }
  const std::size_t n = label.size();
  // Expected: per cluster sum of (unit feature - centre), each block normalized, then the whole.
  std::vector<double> expected(static_cast<std::size_t>(k * dim), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<float> row(f.begin() + static_cast<std::ptrdiff_t>(i * dim),
                           f.begin() + static_cast<std::ptrdiff_t>((i + 1) * dim));
    row = unit(row);
    for (int j = 0; j < dim; ++j)
      expected[static_cast<std::size_t>(label[i] * dim + j)] +=
          row[static_cast<std::size_t>(j)] - centres[static_cast<std::size_t>(label[i] * dim + j)];
  }
  double total = 0.0;
  for (int c = 0; c < k; ++c) {
    double bn = 0.0;
    for (int j = 0; j < dim; ++j)
      bn += expected[static_cast<std::size_t>(c * dim + j)] * expected[static_cast<std::size_t>(c * dim + j)];
    bn = std::sqrt(bn);
    for (int j = 0; j < dim; ++j)
      if (bn > 0) expected[static_cast<std::size_t>(c * dim + j)] /= bn;
    total += bn > 0 ? 1.0 : 0.0;
  }
  for (auto& e : expected) e /= std::sqrt(total);
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(v.assign(&f[i * dim]), label[i]);

  const auto d = v.aggregate(f.data(), n);
  ASSERT_EQ(d.size(), expected.size());
  EXPECT_NEAR(norm(d), 1.0, 1e-6);
  for (std::size_t i = 0; i < d.size(); ++i) EXPECT_NEAR(d[i], expected[i], 1e-5) << i;
  for (int j = 0; j < dim; ++j) EXPECT_EQ(d[static_cast<std::size_t>((k - 1) * dim + j)], 0.0f);  // unused centre

  // The same features in another order give the same descriptor.
  std::vector<std::size_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<float> shuffled;
  for (std::size_t i : perm)
    shuffled.insert(shuffled.end(), f.begin() + static_cast<std::ptrdiff_t>(i * dim),
                    f.begin() + static_cast<std::ptrdiff_t>((i + 1) * dim));
  const auto d2 = v.aggregate(shuffled.data(), n);
  for (std::size_t i = 0; i < d.size(); ++i) EXPECT_NEAR(d2[i], d[i], 1e-6);
  // No features: all zeros.
  const auto empty = v.aggregate(nullptr, 0);
  EXPECT_EQ(empty, std::vector<float>(static_cast<std::size_t>(k * dim), 0.0f));
}

TEST(Vlad, KMeansRecoversSeparatedClusters) {
  std::mt19937 rng(11);
  const int k = 5, dim = 16, per = 150;
  std::vector<std::vector<float>> truth;
  for (int c = 0; c < k; ++c) truth.push_back(randomUnit(rng, dim));
  std::vector<float> f;
  std::vector<int> label;
  std::normal_distribution<float> noise(0.0f, 0.08f);
  std::uniform_real_distribution<float> scale(0.2f, 3.0f);
  for (int i = 0; i < per; ++i)
    for (int c = 0; c < k; ++c) {  // interleaved: no cluster is contiguous in the input
      const float s = scale(rng);
      for (int j = 0; j < dim; ++j)
        f.push_back(s * (truth[static_cast<std::size_t>(c)][static_cast<std::size_t>(j)] + noise(rng)));
      label.push_back(c);
    }
  const auto v = VladVocabulary::fit(f, dim, k, 50, 3);
  ASSERT_EQ(v.k(), k);
  ASSERT_EQ(v.dim(), dim);
  // Each fitted centre points along exactly one true centre, and every true centre is found.
  std::vector<int> match(static_cast<std::size_t>(k), -1);
  for (int c = 0; c < k; ++c) {
    const std::vector<float> centre(v.centres().begin() + c * dim, v.centres().begin() + (c + 1) * dim);
    const auto u = unit(centre);
    for (int g = 0; g < k; ++g) {
      double cs = 0.0;
      for (int j = 0; j < dim; ++j)
        cs += u[static_cast<std::size_t>(j)] * truth[static_cast<std::size_t>(g)][static_cast<std::size_t>(j)];
      if (cs > 0.98) match[static_cast<std::size_t>(c)] = g;
    }
    // a mean of unit vectors with spread noise: shorter than 1
    EXPECT_LT(norm(centre), 1.0);
    EXPECT_GT(norm(centre), 0.9);
  }
  std::vector<int> sorted = match;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(sorted, (std::vector<int>{0, 1, 2, 3, 4}));
  // Assignments reproduce the generating partition.
  for (std::size_t i = 0; i < label.size(); ++i)
    ASSERT_EQ(match[static_cast<std::size_t>(v.assign(&f[i * dim]))], label[i]);
  // A fixed seed gives the same vocabulary.
  EXPECT_EQ(VladVocabulary::fit(f, dim, k, 50, 3).centres(), v.centres());
  EXPECT_THROW(VladVocabulary::fit(std::vector<float>(static_cast<std::size_t>(4 * dim)), dim, k), InputError);
}

TEST(Vlad, LoadsAnyLocViTG14Centres) {
  DLVINS_REQUIRE_SHARED();
  const auto root = t::sharedDir() / "models/anyloc_vlad";
  const auto plain = root / "libtorch_plain/dinov2_vitg14_l31_value_c32_urban_c_centers.plain.pt";
  const auto v = VladVocabulary::load(plain, 1536);
  EXPECT_EQ(v.k(), 32);
  EXPECT_EQ(v.dim(), 1536);
  EXPECT_EQ(v.descriptorSize(), 32u * 1536u);
  // AnyLoc's centres are means of unit features: shorter than one, none degenerate.
  for (int c = 0; c < 32; ++c) {
    const std::vector<float> row(v.centres().begin() + c * 1536, v.centres().begin() + (c + 1) * 1536);
    EXPECT_GT(norm(row), 0.3);
    EXPECT_LT(norm(row), 1.0);
  }
  // The original file (saved by a newer torch) holds the same tensor.
  EXPECT_EQ(VladVocabulary::load(root / "dinov2_vitg14_l31_value_c32/urban/c_centers.pt").centres(), v.centres());
  try {
    VladVocabulary::load(plain, 384);
    ADD_FAILURE() << "no InputError for a 1536-d vocabulary with 384-d features";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().file, plain.string());
    EXPECT_EQ(e.where().field, "dim");
    EXPECT_THAT(e.what(), HasSubstr("1536-d, the features are 384-d"));
  }
}

TEST(Vlad, SaveLoadRoundTripAndBadFiles) {
  std::mt19937 rng(5);
  std::vector<float> f;
  for (int i = 0; i < 200; ++i) {
    const auto r = randomUnit(rng, 12);
    f.insert(f.end(), r.begin(), r.end());
  }
  auto v = VladVocabulary::fit(f, 12, 4);
  v.setFeatures("dinov2_vits14_pretrain layer 10 value width 224");
  const auto dir = t::makeTempDir("vlad");
  v.save(dir / "centres.vlad");
  const auto back = VladVocabulary::load(dir / "centres.vlad", 12);
  EXPECT_EQ(back.k(), 4);
  EXPECT_EQ(back.dim(), 12);
  EXPECT_EQ(back.centres(), v.centres());
  EXPECT_EQ(back.features(), v.features());
  EXPECT_EQ(back.aggregate(f.data(), 200), v.aggregate(f.data(), 200));
  EXPECT_THROW(VladVocabulary::load(dir / "centres.vlad", 384), InputError);

  std::ifstream in(dir / "centres.vlad", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto expectBad = [&](const std::string& name, const std::string& content, const std::string& text) {
    const auto file = t::writeFile(dir / name, content);
    try {
      VladVocabulary::load(file);
      ADD_FAILURE() << "no InputError for " << name;
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().file, file.string());
      EXPECT_THAT(e.what(), HasSubstr(text));
    }
  };
  expectBad("truncated.vlad", bytes.substr(0, bytes.size() - 3), "truncated or corrupt");
  expectBad("text.vlad", "hello\n", "neither a dlvins VLAD vocabulary nor a PyTorch tensor file");
  expectBad("zip.pt", "PK\x03\x04garbage", "not a readable PyTorch zip");
  EXPECT_THROW(VladVocabulary::load(dir / "absent.vlad"), InputError);
}

/// Brute force in double: cosine of every entry with id < before, >= tau, best first, capped.
std::vector<VladDatabase::Result> reference(const std::vector<std::pair<std::uint64_t, std::vector<float>>>& entries,
                                            const std::vector<float>& q, std::size_t max_results, std::uint64_t before,
                                            double tau) {
  std::vector<VladDatabase::Result> out;
  for (const auto& [id, x] : entries) {
    if (id >= before) continue;
    double dot = 0.0;
    for (std::size_t j = 0; j < q.size(); ++j) dot += static_cast<double>(q[j]) * x[j];
    const double s = dot / (norm(q) * norm(x));
    if (s >= tau) out.push_back({id, s});
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.similarity > b.similarity; });
  if (max_results > 0 && out.size() > max_results) out.resize(max_results);
  return out;
}

TEST(VladDatabase, MatchesBruteForceCosine) {
  for (const int dim : {384, 12288}) {
    SCOPED_TRACE(dim);
    std::mt19937 rng(static_cast<unsigned>(dim));
    const int n = dim == 384 ? 400 : 60;
    // Places: a few base descriptors; entries are noisy views of them (so similarities spread over
    // [0, 1]), unnormalized, with ids not in insertion order.
    std::vector<std::vector<float>> places;
    for (int p = 0; p < 8; ++p) places.push_back(randomUnit(rng, dim));
    std::normal_distribution<float> g;
    std::uniform_real_distribution<float> mix(0.0f, 1.5f);
    VladDatabase db(static_cast<std::size_t>(dim));
    std::vector<std::pair<std::uint64_t, std::vector<float>>> entries;
    const auto view = [&](const std::vector<float>& base) {
      const float a = mix(rng);
      std::vector<float> x(base.size());
      for (std::size_t j = 0; j < x.size(); ++j)
        x[j] = 3.0f * (base[j] + a * g(rng) / std::sqrt(static_cast<float>(dim)));
      return x;
    };
    for (int i = 0; i < n; ++i) {
      const auto id = static_cast<std::uint64_t>((i * 37) % n);
      entries.emplace_back(id, view(places[static_cast<std::size_t>(i % 8)]));
      db.add(id, entries.back().second);
    }
    EXPECT_EQ(db.size(), static_cast<std::size_t>(n));
    int nonempty = 0;
    for (int qi = 0; qi < 12; ++qi) {
      const auto q = view(places[static_cast<std::size_t>(qi % 8)]);
      const std::size_t max_results = static_cast<std::size_t>(qi % 4);  // 0 = no limit
      const std::uint64_t before = static_cast<std::uint64_t>(n - qi * (n / 16));
      const double tau = qi % 3 == 0 ? -1.0 : 0.6;
      const auto got = db.query(q, max_results, before, tau);
      const auto want = reference(entries, q, max_results, before, tau);
      ASSERT_EQ(got.size(), want.size()) << "query " << qi;
      nonempty += !got.empty();
      for (std::size_t r = 0; r < got.size(); ++r) {
        EXPECT_EQ(got[r].entry, want[r].entry) << "query " << qi << " rank " << r;
        EXPECT_NEAR(got[r].similarity, want[r].similarity, 1e-6);
        EXPECT_LT(got[r].entry, before);
        EXPECT_GE(got[r].similarity, tau);
      }
    }
    EXPECT_GT(nonempty, 6);
    EXPECT_THROW(db.add(1, std::vector<float>(static_cast<std::size_t>(dim) + 1)), InputError);
    EXPECT_THROW(db.query(std::vector<float>(3), 1, 10, 0.0), InputError);
  }
}

TEST(VladDatabase, ZeroDescriptorsHaveZeroSimilarity) {
  VladDatabase db(4);
  db.add(0, {0, 0, 0, 0});
  db.add(1, {1, 0, 0, 0});
  const auto r = db.query({2, 0, 0, 0}, 0, 10, -1.0);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].entry, 1u);
  EXPECT_NEAR(r[0].similarity, 1.0, 1e-9);
  EXPECT_EQ(r[1].entry, 0u);
  EXPECT_EQ(r[1].similarity, 0.0);
}

TEST(Vlad, TrainingFitsThePatchFeaturesOfTheImages) {
  // The DINOv2 parity fixture's small network (width 32, 2 heads) on a few generated images.
  dlvins::dnn::Dinov2Options o;
  o.heads = 2;
  o.layer = 1;
  o.input_width = 56;
  auto net = dlvins::dnn::Dinov2::load(t::sourceDir() / "tests/data/dinov2/small_dinov2.pth", o);
  const auto dir = t::makeTempDir("vlad_train");
  std::mt19937 rng(2);
  std::vector<fs::path> files;
  std::vector<float> all, feats;
  for (int i = 0; i < 3; ++i) {
    dlvins::Image8U im;
    im.width = 84;
    im.height = 70;
    im.pixels.resize(84 * 70);
    for (auto& p : im.pixels) p = static_cast<std::uint8_t>(rng() & 0xff);
    files.push_back(dir / fmt::format("{}.png", i));
    dlvins::io::writePng(im, files.back());
    int rows = 0, cols = 0;
    net->patchFeatures(im, feats, rows, cols);
    all.insert(all.end(), feats.begin(), feats.end());
  }
  dlvins::loop::VladTrainOptions to;
  to.k = 4;
  to.max_features = 0;
  std::size_t calls = 0;
  const auto v = dlvins::loop::trainVladVocabulary(*net, files, to, [&](std::size_t done, std::size_t total) {
    EXPECT_EQ(total, 3u);
    EXPECT_EQ(done, ++calls);
  });
  EXPECT_EQ(v.centres(), VladVocabulary::fit(all, 32, 4, to.iterations, to.seed).centres());
  EXPECT_THAT(v.features(), HasSubstr("small_dinov2 layer 1 value"));
  // A sample smaller than all features still gives k centres of the right size.
  to.max_features = 20;
  EXPECT_EQ(dlvins::loop::trainVladVocabulary(*net, files, to).k(), 4);
  to.k = 100;  // more centres than features
  EXPECT_THROW(dlvins::loop::trainVladVocabulary(*net, files, to), InputError);
  EXPECT_THROW(dlvins::loop::trainVladVocabulary(*net, {dir / "absent.png"}, to), InputError);
}

}  // namespace
