// LightGlue / LighterGlue against the official implementation (fixtures made by
// tools/fixtures/lightglue_reference.py from cvg/LightGlue), the official key layouts at full size,
// batching, adaptive depth / width, edge cases, and LighterGlue's trained ONNX weights on real
// EuRoC stereo pairs checked against the calibration's epipolar geometry.
#include <algorithm>
#include <fstream>
#include <iostream>
#include <numeric>
#include <random>

#include <c10/core/InferenceMode.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/learned_extractors.h"
#include "dlvins/dnn/lightglue.h"
#include "dlvins/dnn/lightglue_matcher.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/frontend/matcher.h"
#include "dlvins/io/image_io.h"
#include "support/euroc_stereo.h"
#include "support/test_paths.h"

namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;
using dlvins::InputError;
using dlvins::dnn::LightGlue;
using dlvins::dnn::LightGlueConfig;
using dlvins::dnn::LightGlueImage;
using dlvins::dnn::LightGlueMatcher;
using dlvins::dnn::StateDict;
using dlvins::frontend::Match;
using dlvins::frontend::MatcherOptions;
using dlvins::frontend::MatchFeatures;
using ::testing::HasSubstr;

fs::path fixtureDir() { return t::sourceDir() / "tests/data/lightglue"; }

float maxDiff(const torch::Tensor& a, const torch::Tensor& b) {
  EXPECT_EQ(a.sizes(), b.sizes());
  if (a.sizes() != b.sizes()) return 1e9f;
  return (a - b).abs().max().item<float>();
}

/// Upstream's normalize_keypoints: (kpts - size/2) / (max(size)/2).
torch::Tensor normalize(const torch::Tensor& k, const torch::Tensor& size) { return (k - size / 2) / (size.max() / 2); }

MatchFeatures features(const torch::Tensor& kpts, const torch::Tensor& desc, const torch::Tensor& size) {
  MatchFeatures f;
  const auto k = kpts.accessor<float, 2>();
  for (int64_t i = 0; i < kpts.size(0); ++i) f.px.emplace_back(k[i][0], k[i][1]);
  f.descriptors.resize(desc.size(0), desc.size(1));
  const auto d = desc.accessor<float, 2>();
  for (int64_t i = 0; i < desc.size(0); ++i)
    for (int64_t j = 0; j < desc.size(1); ++j) f.descriptors(i, j) = d[i][j];
  f.width = static_cast<int>(size[0].item<float>());
  f.height = static_cast<int>(size[1].item<float>());
  return f;
}

/// Upstream's matches0 ([m], -1 = none) as (i, j) pairs.
std::vector<std::pair<int, int>> pairsOf(const torch::Tensor& matches0) {
  std::vector<std::pair<int, int>> out;
  const auto a = matches0.accessor<int64_t, 1>();
  for (int64_t i = 0; i < matches0.size(0); ++i)
    if (a[i] >= 0) out.emplace_back(static_cast<int>(i), static_cast<int>(a[i]));
  return out;
}
std::vector<std::pair<int, int>> pairsOf(const std::vector<Match>& m) {
  std::vector<std::pair<int, int>> out;
  for (const auto& x : m) out.emplace_back(x.i, x.j);
  return out;
}
std::vector<std::pair<int, int>> pairsOf(const dlvins::dnn::LightGlueResult& r) {
  std::vector<std::pair<int, int>> out;
  for (std::size_t k = 0; k < r.i.size(); ++k) out.emplace_back(r.i[k], r.j[k]);
  return out;
}

struct Fixture {
  StateDict io;
  std::unique_ptr<LightGlue> net;
  std::pair<LightGlueImage, LightGlueImage> pair() const {
    return {{normalize(io.at("kpts0"), io.at("size0")), io.at("desc0")},
            {normalize(io.at("kpts1"), io.at("size1")), io.at("desc1")}};
  }
};

Fixture loadFixture(double depth, double width) {
  Fixture f;
  f.io = dlvins::dnn::loadCheckpoint(fixtureDir() / "small_io.pth");
  LightGlueConfig c;
  c.depth_confidence = depth;
  c.width_confidence = width;
  c.filter_threshold = f.io.at("filter_threshold").item<double>();
  f.net = LightGlue::fromFile(fixtureDir() / "small_lightglue.pth", c);
  return f;
}

// ---- 1. parity with cvg/LightGlue (small config, seeded random weights) ----

TEST(LightGlueParity, ConfigIsInferredFromTheReleasedLayout) {
  const auto f = loadFixture(-1, -1);
  const auto& c = f.net->config();
  EXPECT_EQ(c.n_layers, 3);
  EXPECT_EQ(c.descriptor_dim, 24);
  EXPECT_EQ(c.num_heads, 2);
  EXPECT_EQ(c.input_dim, 16);
  EXPECT_FALSE(c.add_scale_ori);
  EXPECT_TRUE(f.net->hasConfidenceHeads());
  // upstream's schedule: 0.8 + 0.1 exp(-4 i / n)
  EXPECT_NEAR(c.confidenceThreshold(0), 0.9, 1e-12);
  EXPECT_NEAR(c.confidenceThreshold(2), 0.8 + 0.1 * std::exp(-8.0 / 3.0), 1e-12);
}

TEST(LightGlueParity, LayerByLayerWithAdaptiveOff) {
  c10::InferenceMode guard;
  const auto f = loadFixture(-1, -1);
  dlvins::dnn::LightGlueTrace trace;
  const auto r = f.net->match({f.pair()}, &trace).at(0);
  EXPECT_LT(maxDiff(trace.encoding0, f.io.at("enc0")), 1e-5f);
  EXPECT_LT(maxDiff(trace.encoding1, f.io.at("enc1")), 1e-5f);
  ASSERT_EQ(trace.desc0.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(maxDiff(trace.desc0[i], f.io.at(fmt::format("layer{}.desc0", i))), 1e-4f) << "layer " << i;
    EXPECT_LT(maxDiff(trace.desc1[i], f.io.at(fmt::format("layer{}.desc1", i))), 1e-4f) << "layer " << i;
  }
  EXPECT_LT(maxDiff(r.log_assignment, f.io.at("scores")), 1e-4f);
  EXPECT_EQ(r.layers, f.io.at("stop").item<int64_t>());
  const auto want = pairsOf(f.io.at("matches0"));
  ASSERT_FALSE(want.empty()) << "the fixture should have matches";
  EXPECT_EQ(pairsOf(r), want);
  const auto ms = f.io.at("mscores0").accessor<float, 1>();
  for (std::size_t k = 0; k < r.i.size(); ++k) EXPECT_NEAR(r.scores[k], ms[r.i[k]], 1e-5);
}

TEST(LightGlueParity, EarlyExitAndPruningAsUpstream) {
  c10::InferenceMode guard;
  auto f = loadFixture(0, 0);
  f.net->setAdaptive(f.io.at("adaptive.depth_confidence").item<double>(),
                     f.io.at("adaptive.width_confidence").item<double>());
  const auto r = f.net->match({f.pair()}).at(0);
  EXPECT_EQ(r.layers, f.io.at("adaptive.stop").item<int64_t>());
  EXPECT_LT(r.layers, 3) << "the fixture exits early";
  // Points kept to the end: upstream's prune counter reached its maximum.
  for (const auto& [kept, key] : {std::pair{r.kept0, "adaptive.prune0"}, std::pair{r.kept1, "adaptive.prune1"}}) {
    const auto prune = f.io.at(key);
    const auto want = torch::nonzero(prune == prune.max()).squeeze(1);
    EXPECT_TRUE(torch::equal(kept, want)) << key;
    EXPECT_LT(want.size(0), prune.size(0)) << key << ": the fixture prunes";
  }
  EXPECT_LT(maxDiff(r.log_assignment, f.io.at("adaptive.scores")), 1e-4f);
  EXPECT_EQ(pairsOf(r), pairsOf(f.io.at("adaptive.matches0")));
}

TEST(LightGlueParity, MatcherNormalizesPixelsAsUpstream) {
  const auto f = loadFixture(-1, -1);
  MatcherOptions o;
  o.checkpoint = (fixtureDir() / "small_lightglue.pth").string();
  o.depth_confidence = o.width_confidence = -1;
  o.filter_threshold = f.io.at("filter_threshold").item<double>();
  LightGlueMatcher m(o, "");
  const auto a = features(f.io.at("kpts0"), f.io.at("desc0"), f.io.at("size0"));
  const auto b = features(f.io.at("kpts1"), f.io.at("desc1"), f.io.at("size1"));
  const auto got = m.match(a, b);
  EXPECT_EQ(pairsOf(got), pairsOf(f.io.at("matches0")));
  EXPECT_EQ(m.lastStats().layers, 3);
}

// ---- 2. the official layouts at full size ----

struct Layout {
  const char* name;
  LightGlueConfig config;
};

std::vector<Layout> officialLayouts() {
  const auto make = [](int in, int d, int layers, int heads, bool sift) {
    LightGlueConfig c;
    c.input_dim = in, c.descriptor_dim = d, c.n_layers = layers, c.num_heads = heads, c.add_scale_ori = sift;
    return c;
  };
  return {{"superpoint_lightglue", make(256, 256, 9, 4, false)},
          {"aliked_lightglue", make(128, 256, 9, 4, false)},
          {"disk_lightglue", make(128, 256, 9, 4, false)},
          {"sift_lightglue", make(128, 256, 9, 4, true)},
          {"xfeat-lighterglue", make(64, 96, 6, 1, false)}};
}

/// Seeded random weights under the official names (`released`: self_attn.N.*; else
/// transformers.N.self_attn.* under `prefix`).
StateDict randomWeights(const LightGlueConfig& c, bool released, const std::string& prefix, int seed) {
  torch::manual_seed(seed);
  StateDict d;
  for (const auto& [key, shape] : LightGlue::parameterShapes(c)) {
    std::string k = key;
    if (!released)
      for (const std::string b : {"self_attn.", "cross_attn."})
        if (k.rfind(b, 0) == 0) {
          const auto dot = k.find('.', b.size());
          k = "transformers." + k.substr(b.size(), dot - b.size()) + "." + b + k.substr(dot + 1);
        }
    const bool ln_weight = k.find("ffn.1.weight") != std::string::npos;
    d[prefix + k] = ln_weight ? torch::ones(shape) : torch::randn(shape) / std::sqrt(static_cast<double>(shape.back()));
  }
  return d;
}

MatchFeatures randomFeatures(int n, int dim, bool sift, int seed, int w = 752, int h = 480) {
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::uniform_real_distribution<double> ux(4, w - 5), uy(4, h - 5);  // shifted copies stay inside
  std::normal_distribution<float> g;
  MatchFeatures f;
  f.width = w, f.height = h;
  f.descriptors.resize(n, dim);
  for (int i = 0; i < n; ++i) {
    f.px.emplace_back(ux(rng), uy(rng));
    for (int j = 0; j < dim; ++j) f.descriptors(i, j) = g(rng);
    f.descriptors.row(i).normalize();
    if (sift) {
      f.scales.push_back(1.0f + std::abs(g(rng)) * 3.0f);
      f.orientations.push_back(g(rng));
    }
  }
  return f;
}

/// b = a seen again: the same descriptors (slightly perturbed), positions shifted, order shuffled.
MatchFeatures shuffledCopy(const MatchFeatures& a, int seed, std::vector<int>* perm_out = nullptr) {
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::vector<int> perm(a.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::normal_distribution<float> g(0, 0.02f);
  MatchFeatures b = a;
  for (std::size_t k = 0; k < perm.size(); ++k) {
    const auto src = static_cast<std::size_t>(perm[k]);
    b.px[k] = a.px[src] + Eigen::Vector2d(3.0, -2.0);
    for (Eigen::Index j = 0; j < a.descriptors.cols(); ++j)
      b.descriptors(static_cast<Eigen::Index>(k), j) = a.descriptors(static_cast<Eigen::Index>(src), j) + g(rng);
    if (!a.scales.empty()) b.scales[k] = a.scales[src], b.orientations[k] = a.orientations[src];
  }
  if (perm_out) *perm_out = perm;
  return b;
}

TEST(LightGlueLayouts, OfficialShapesLoadInBothLayoutsAndRun) {
  const auto dir = t::makeTempDir("lightglue_layouts");
  for (const auto& l : officialLayouts()) {
    for (const bool released : {true, false}) {
      const auto file = dir / fmt::format("{}_{}.pth", l.name, released ? "released" : "module");
      dlvins::dnn::saveCheckpoint(randomWeights(l.config, released, released ? "" : "matcher.", 3), file);
      MatcherOptions o;
      o.checkpoint = file.string();
      o.depth_confidence = o.width_confidence = -1;
      LightGlueMatcher m(o, "");
      const auto& c = m.network().config();
      EXPECT_EQ(c.n_layers, l.config.n_layers) << file;
      EXPECT_EQ(c.descriptor_dim, l.config.descriptor_dim) << file;
      EXPECT_EQ(c.num_heads, l.config.num_heads) << file;
      EXPECT_EQ(c.input_dim, l.config.input_dim) << file;
      EXPECT_EQ(c.add_scale_ori, l.config.add_scale_ori) << file;
      const auto a = randomFeatures(64, l.config.input_dim, l.config.add_scale_ori, 1);
      const auto b = randomFeatures(80, l.config.input_dim, l.config.add_scale_ori, 2);
      const auto matches = m.match(a, b);
      EXPECT_EQ(m.lastStats().layers, l.config.n_layers);
      for (const auto& x : matches) {
        EXPECT_TRUE(x.i >= 0 && x.i < 64 && x.j >= 0 && x.j < 80);
        EXPECT_GT(x.score, 0.1f);
        EXPECT_LE(x.score, 1.0f);
      }
    }
  }
}

TEST(LightGlueLayouts, WrongDescriptorSizeNamesTheFileAndSizes) {
  const auto dir = t::makeTempDir("lightglue_wrong_dim");
  const auto file = dir / "superpoint_lightglue.pth";
  dlvins::dnn::saveCheckpoint(randomWeights(officialLayouts()[0].config, true, "", 4), file);
  MatcherOptions o;
  o.checkpoint = file.string();
  try {
    LightGlueMatcher m(o, "aliked");
    FAIL() << "superpoint_lightglue with ALIKED's 128-d descriptors must be rejected";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(file.string()));
    EXPECT_THAT(e.what(), HasSubstr("256"));
    EXPECT_THAT(e.what(), HasSubstr("128"));
  }
  LightGlueMatcher m(o, "");  // not checked at construction: matchBatch checks the features given
  const auto a = randomFeatures(10, 128, false, 1), b = randomFeatures(10, 128, false, 2);
  try {
    m.match(a, b);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(file.string()));
    EXPECT_THAT(e.what(), HasSubstr("128-d descriptors given, the checkpoint takes 256-d"));
  }
}

TEST(LightGlueLayouts, TruncatedOrForeignFilesAreInputErrors) {
  const auto dir = t::makeTempDir("lightglue_bad");
  const auto good = dir / "good.pth";
  dlvins::dnn::saveCheckpoint(randomWeights(officialLayouts()[4].config, true, "", 5), good);
  std::ifstream in(good, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto truncated = t::writeFile(dir / "truncated.pth", bytes.substr(0, bytes.size() / 2));
  const auto foreign = dir / "foreign.pth";
  dlvins::dnn::saveCheckpoint({{"conv1.weight", torch::zeros({4, 1, 3, 3})}}, foreign);
  // A LightGlue file with one tensor of the wrong shape.
  auto dict = randomWeights(officialLayouts()[4].config, true, "", 5);
  dict["cross_attn.2.to_v.weight"] = torch::zeros({96, 95});
  const auto misshapen = dir / "misshapen.pth";
  dlvins::dnn::saveCheckpoint(dict, misshapen);
  for (const auto& file : {truncated, foreign, misshapen}) {
    MatcherOptions o;
    o.checkpoint = file.string();
    try {
      LightGlueMatcher m(o, "xfeat");
      ADD_FAILURE() << file << " loaded";
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr(file.string()));
    }
  }
}

TEST(LightGlueRegistry, DefaultCheckpointPerExtractorAndMissingFileMessage) {
  dlvins::dnn::registerLearnedExtractors();
  EXPECT_TRUE(dlvins::frontend::matcherRegistry().has("lightglue"));
  EXPECT_EQ(dlvins::dnn::defaultLightGlueModel("superpoint"), "superpoint_lightglue");
  EXPECT_EQ(dlvins::dnn::defaultLightGlueModel("xfeat"), "xfeat-lighterglue");
  EXPECT_EQ(dlvins::dnn::defaultLightGlueModel("raco"), "raco_aliked_lightglue");
  MatcherOptions o;
  o.models_dir = t::makeTempDir("lightglue_models").string();
  try {
    dlvins::frontend::makeMatcher(o, "superpoint");
    FAIL() << "superpoint_lightglue.pth is not shipped";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("https://github.com/cvg/LightGlue/releases/download/v0.1_arxiv/"
                                    "superpoint_lightglue.pth"));
    EXPECT_THAT(e.what(), HasSubstr(o.models_dir));
    EXPECT_THAT(e.what(), HasSubstr("matcher.models_dir"));
    EXPECT_EQ(e.where().field, "matcher.checkpoint");
  }
  o.checkpoint = "no_such_model";
  EXPECT_THROW(dlvins::frontend::makeMatcher(o, "superpoint"), InputError);
  o.checkpoint = (fixtureDir() / "small_lightglue.pth").string();
  EXPECT_THROW(dlvins::frontend::makeMatcher(o, "superpoint"), InputError) << "16-d input, superpoint gives 256";
  EXPECT_NE(dlvins::frontend::makeMatcher(o, ""), nullptr);
}

TEST(LightGlueRegistry, CatalogChecksAcceptTheOfficialLayout) {
  // A file with the official names and shapes passes `dlvins models`' checks (and a wrong one fails).
  const auto root = t::makeTempDir("lightglue_catalog");
  const auto layouts = officialLayouts();
  for (std::size_t k = 0; k < 4; ++k) {
    const auto& info = dlvins::dnn::modelInfo(layouts[k].name);
    EXPECT_THAT(info.url, HasSubstr("https://github.com/cvg/LightGlue/releases/download/v0.1_arxiv/"));
    fs::create_directories(root / "lightglue");
    dlvins::dnn::saveCheckpoint(randomWeights(layouts[k].config, true, "", 20), root / info.files.at(0));
    const auto check = dlvins::dnn::verifyModel(info, root.string());
    EXPECT_TRUE(check.found && check.ok) << info.name << ": " << fmt::format("{}", fmt::join(check.problems, "; "));
  }
  dlvins::dnn::saveCheckpoint(randomWeights(layouts[0].config, true, "", 21),
                              root / dlvins::dnn::modelInfo("sift_lightglue").files.at(0));
  EXPECT_FALSE(dlvins::dnn::verifyModel(dlvins::dnn::modelInfo("sift_lightglue"), root.string()).ok)
      << "SuperPoint's 2-input positional encoding is not SIFT's";
  EXPECT_NO_THROW(dlvins::dnn::modelInfo("raco_aliked_lightglue"));
  EXPECT_NO_THROW(dlvins::dnn::modelInfo("xfeat-lighterglue"));
}

// ---- 3. adaptive on == off where nothing exits or is pruned ----

TEST(LightGlueAdaptive, SameMatchesAsNoAdaptiveWhenNothingTriggers) {
  c10::InferenceMode guard;
  const auto dir = t::makeTempDir("lightglue_adaptive");
  const auto file = dir / "sp.pth";
  auto dict = randomWeights(officialLayouts()[0].config, true, "", 6);
  // Every token unconfident (sigmoid(-30) ~ 0 < threshold): no early exit, and unconfident tokens are
  // never pruned, whatever their matchability.
  for (int i = 0; i < 8; ++i) dict[fmt::format("token_confidence.{}.token.0.bias", i)].fill_(-30.0f);
  dlvins::dnn::saveCheckpoint(dict, file);
  MatcherOptions on, off;
  on.checkpoint = off.checkpoint = file.string();
  off.depth_confidence = off.width_confidence = -1;
  LightGlueMatcher a(on, "superpoint"), b(off, "superpoint");
  const auto f0 = randomFeatures(200, 256, false, 7);
  const auto f1 = shuffledCopy(f0, 8);
  const auto ma = a.match(f0, f1), mb = b.match(f0, f1);
  EXPECT_EQ(a.lastStats().layers, 9);
  EXPECT_EQ(pairsOf(ma), pairsOf(mb));
  EXPECT_GT(ma.size(), 20u);
  for (std::size_t k = 0; k < std::min(ma.size(), mb.size()); ++k) EXPECT_NEAR(ma[k].score, mb[k].score, 1e-5);
  // ... and with confident tokens it does exit early (the switch is live).
  for (int i = 0; i < 8; ++i) dict[fmt::format("token_confidence.{}.token.0.bias", i)].fill_(30.0f);
  dlvins::dnn::saveCheckpoint(dict, file);
  LightGlueMatcher c(on, "superpoint");
  c.match(f0, f1);
  EXPECT_EQ(c.lastStats().layers, 1);
}

// ---- batching: one padded batch equals each pair alone ----

TEST(LightGlueBatch, TwoPairsOfDifferentSizesEqualEachPairAlone) {
  for (const double width : {-1.0, 0.5}) {
    auto f = loadFixture(-1, -1);
    f.net->setAdaptive(width > 0 ? 0.95 : -1, width);
    c10::InferenceMode guard;
    const auto p0 = f.pair();
    // pair 1: a subset of the fixture's images (other counts on both sides), swapped
    const auto sub = [](const LightGlueImage& im, int64_t n) {
      return LightGlueImage{im.keypoints.narrow(0, 0, n), im.descriptors.narrow(0, 0, n)};
    };
    const std::pair<LightGlueImage, LightGlueImage> p1{sub(p0.second, 27), sub(p0.first, 19)};
    const auto both = f.net->match({p0, p1});
    const auto a = f.net->match({p0}).at(0), b = f.net->match({p1}).at(0);
    EXPECT_EQ(pairsOf(both[0]), pairsOf(a)) << width;
    EXPECT_EQ(pairsOf(both[1]), pairsOf(b)) << width;
    EXPECT_EQ(both[0].layers, a.layers);
    EXPECT_EQ(both[1].layers, b.layers);
    // float rounding of the batched GEMMs (log-assignment entries are O(10))
    EXPECT_LT(maxDiff(both[0].log_assignment, a.log_assignment), 1e-4f);
    EXPECT_LT(maxDiff(both[1].log_assignment, b.log_assignment), 1e-4f);
  }
}

TEST(LightGlueBatch, MatcherBatchOfTwoEqualsSingles) {
  const auto dir = t::makeTempDir("lightglue_batch");
  const auto file = dir / "xf.pth";
  dlvins::dnn::saveCheckpoint(randomWeights(officialLayouts()[4].config, true, "", 9), file);
  MatcherOptions o;
  o.checkpoint = file.string();
  LightGlueMatcher m(o, "xfeat");
  const auto a0 = randomFeatures(150, 64, false, 10), a1 = shuffledCopy(a0, 11);
  const auto b0 = randomFeatures(90, 64, false, 12), b1 = shuffledCopy(b0, 13);
  const auto batch = m.matchBatch({{&a0, &a1}, {&b0, &b1}});
  EXPECT_EQ(pairsOf(batch.at(0)), pairsOf(m.match(a0, a1)));
  EXPECT_EQ(pairsOf(batch.at(1)), pairsOf(m.match(b0, b1)));
}

// ---- 5. edge cases ----

TEST(LightGlueEdges, FewKeypointsGiveEmptyResultsAndBadInputIsRejected) {
  MatcherOptions o;
  o.checkpoint = (fixtureDir() / "small_lightglue.pth").string();
  LightGlueMatcher m(o, "");
  const auto full = randomFeatures(20, 16, false, 14);
  for (const int n : {0, 1}) {
    auto few = randomFeatures(n, 16, false, 15);
    EXPECT_TRUE(m.match(few, full).empty()) << n;
    EXPECT_TRUE(m.match(full, few).empty()) << n;
    EXPECT_TRUE(m.match(few, few).empty()) << n;
  }
  const auto batch = m.matchBatch({{&full, &full}, {&full, &full}});
  EXPECT_EQ(batch.size(), 2u);
  // One empty pair in a batch does not disturb the other.
  const auto empty = randomFeatures(0, 16, false, 16);
  const auto mixed = m.matchBatch({{&empty, &full}, {&full, &full}});
  EXPECT_TRUE(mixed[0].empty());
  EXPECT_EQ(pairsOf(mixed[1]), pairsOf(m.match(full, full)));
  // Keypoints that do not belong to the image size given.
  auto outside = full;
  outside.width = 100, outside.height = 80;
  EXPECT_THROW(m.match(outside, full), InputError);
  auto no_size = full;
  no_size.width = 0;
  EXPECT_THROW(m.match(no_size, full), InputError);
  auto short_desc = full;
  short_desc.descriptors.conservativeResize(10, 16);
  EXPECT_THROW(m.match(short_desc, full), InputError);
}

TEST(LightGlueEdges, EverythingPrunedGivesAnEmptyResult) {
  c10::InferenceMode guard;
  auto f = loadFixture(-1, -1);
  // Without early exit no token protects a point; width 1e-6 keeps only matchability > 1 - 1e-6.
  f.net->setAdaptive(-1, 1e-6);
  const auto p = f.pair();
  const auto r = f.net->match({p, p});
  for (const auto& x : r) {
    EXPECT_TRUE(x.i.empty());
    EXPECT_EQ(x.layers, 1) << "pruned to nothing after the first layer";
  }
}

TEST(LightGlueEdges, SiftNeedsScalesAndOrientations) {
  const auto dir = t::makeTempDir("lightglue_sift");
  const auto file = dir / "sift.pth";
  dlvins::dnn::saveCheckpoint(randomWeights(officialLayouts()[3].config, true, "", 17), file);
  MatcherOptions o;
  o.checkpoint = file.string();
  LightGlueMatcher m(o, "sift");
  const auto a = randomFeatures(30, 128, false, 18), b = randomFeatures(30, 128, false, 19);
  EXPECT_THROW(m.match(a, b), InputError);
}

// ---- 4. LighterGlue's trained weights (ONNX, first 3 of 6 layers) on real stereo pairs ----

std::vector<fs::path> frames(const std::string& cam) {
  std::vector<fs::path> f;
  for (const auto& e : fs::directory_iterator(t::eurocClipMav0() / cam / "data")) f.push_back(e.path());
  std::sort(f.begin(), f.end());
  return f;
}

MatchFeatures toFeatures(const dlvins::frontend::Keypoints& k, int w, int h) {
  MatchFeatures f;
  f.px = k.px;
  f.descriptors = k.descriptors;
  f.width = w, f.height = h;
  return f;
}

/// Distance [px at cam1's fx] of a match to its epipolar line (calibration's essential matrix,
/// distortion undone by unproject); negative when a point does not unproject.
double epipolarDistance(const t::EurocStereo& s, const Eigen::Vector2d& p0, const Eigen::Vector2d& p1) {
  Eigen::Vector3d b0, b1;
  if (!s.cam0.model->unproject(p0, b0) || !s.cam1.model->unproject(p1, b1)) return -1;
  const Eigen::Vector3d l = s.E.transpose() * (b0 / b0.z());  // x1^T E^T x0 = 0
  return std::abs((b1 / b1.z()).dot(l)) / l.head<2>().norm() * s.cam1.model->parameters()[0];
}

TEST(LighterGlueReal, StereoMatchesFollowTheEpipolarGeometry) {
  DLVINS_REQUIRE_SHARED();
  const fs::path onnx = t::sharedDir() / "models/xfeat/lighterglue_first3of6layers.onnx";
  if (!fs::exists(onnx)) GTEST_SKIP() << onnx << " absent";
  dlvins::dnn::registerLearnedExtractors();
  dlvins::frontend::ExtractorOptions eo;
  eo.models_dir = (t::sharedDir() / "models").string();
  auto xfeat = dlvins::frontend::makeExtractor("xfeat", eo);
  MatcherOptions o;
  o.checkpoint = onnx.string();
  LightGlueMatcher lg(o, "xfeat");
  EXPECT_EQ(lg.network().config().n_layers, 3);
  EXPECT_EQ(lg.network().config().descriptor_dim, 96);
  EXPECT_EQ(lg.network().config().input_dim, 64);
  EXPECT_FALSE(lg.network().hasConfidenceHeads());
  const auto stereo = t::loadEurocStereo();
  const auto c0 = frames("cam0"), c1 = frames("cam1");
  // Threshold: 2 px at cam1's fx (~457 px). EuRoC's calibration puts true correspondences within
  // a fraction of a pixel of their epipolar lines and XFeat localizes to about a pixel, so 2 px
  // keeps nearly every true match, while a 4 px band covers ~1% of a 480-row image: wrong matches
  // fall in it mostly where stereo pairs look alike along the same rows (repetitive texture).
  constexpr double kPx = 2.0;
  int total_lg = 0, good_lg = 0, total_nn = 0, good_nn = 0;
  for (const std::size_t f : {std::size_t{10}, c0.size() / 2, c0.size() - 10}) {
    const auto im0 = dlvins::io::readGrayImage(c0.at(f)), im1 = dlvins::io::readGrayImage(c1.at(f));
    const auto k0 = xfeat->extract(im0, 1024, nullptr), k1 = xfeat->extract(im1, 1024, nullptr);
    const auto a = toFeatures(k0, im0.width, im0.height), b = toFeatures(k1, im1.width, im1.height);
    const auto m = lg.match(a, b);
    for (const auto& x : m) {
      ++total_lg;
      const double dist = epipolarDistance(stereo, a.px[x.i], b.px[x.j]);
      good_lg += dist >= 0 && dist < kPx;
    }
    const Eigen::MatrixXf s = a.descriptors * b.descriptors.transpose();  // mutual NN on the same descriptors
    for (Eigen::Index i = 0; i < s.rows(); ++i) {
      Eigen::Index j, i2;
      s.row(i).maxCoeff(&j);
      s.col(j).maxCoeff(&i2);
      if (i2 != i) continue;
      ++total_nn;
      const double dist =
          epipolarDistance(stereo, a.px[static_cast<std::size_t>(i)], b.px[static_cast<std::size_t>(j)]);
      good_nn += dist >= 0 && dist < kPx;
    }
  }
  const double share_lg = total_lg ? static_cast<double>(good_lg) / total_lg : 0.0;
  const double share_nn = total_nn ? static_cast<double>(good_nn) / total_nn : 0.0;
  std::cout << fmt::format(
      "[ LighterGlue ONNX ] 3 stereo pairs: {} matches, {:.1f}% within {} px of the epipolar line; "
      "mutual NN: {} matches, {:.1f}%\n",
      total_lg, 100 * share_lg, kPx, total_nn, 100 * share_nn);
  EXPECT_GT(total_lg, 3 * 150);
  EXPECT_GT(share_lg, 0.75);  // measured 80.5% (3 of 6 trained layers); mutual NN 68.5%
  EXPECT_GT(share_lg, share_nn);
}

}  // namespace
