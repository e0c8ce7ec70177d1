// SuperPoint, ALIKED and RaCo through the extractor registry (`makeExtractor`), as the LK front-ends
// use them: ALIKED with the official checkpoints of ../shared/models/aliked on a real EuRoC frame;
// SuperPoint and RaCo (whose official weights cannot be had offline) with seeded random weights in
// the official layout, written with saveCheckpoint into a temporary models_dir.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/learned_extractors.h"
#include "dlvins/dnn/raco.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/io/image_io.h"
#include "support/test_paths.h"

namespace dlvins::dnn {
namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;
using frontend::ExtractorOptions;
using frontend::Keypoints;

constexpr int kAll = 100000;  // no cap in practice

Image8U eurocFrame(int index) {
  std::vector<fs::path> f;
  for (const auto& e : fs::directory_iterator(t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data"))
    f.push_back(e.path());
  std::sort(f.begin(), f.end());
  return io::readGrayImage(f.at(static_cast<size_t>(index)));
}

std::unique_ptr<frontend::Extractor> make(const std::string& name, ExtractorOptions o) {
  registerLearnedExtractors();
  return frontend::makeExtractor(name, o);
}

void expectInside(const Keypoints& k, int w, int h) {
  for (const auto& p : k.px) {
    EXPECT_GE(p.x(), -0.5);
    EXPECT_GE(p.y(), -0.5);
    EXPECT_LT(p.x(), w - 0.5);
    EXPECT_LT(p.y(), h - 0.5);
  }
}

void expectBestFirst(const Keypoints& k) {
  for (size_t i = 1; i < k.scores.size(); ++i) EXPECT_GE(k.scores[i - 1], k.scores[i]) << i;
  for (float s : k.scores) {
    EXPECT_GE(s, 0.0f);
    EXPECT_LE(s, 1.0f);
  }
}

void expectUnitRows(const Keypoints& k, int dim) {
  ASSERT_EQ(k.descriptors.rows(), static_cast<Eigen::Index>(k.size()));
  ASSERT_EQ(k.descriptors.cols(), dim);
  for (Eigen::Index i = 0; i < k.descriptors.rows(); ++i) EXPECT_NEAR(k.descriptors.row(i).norm(), 1.0, 1e-4) << i;
}

/// Fraction of `a`'s keypoints with one of `b`'s within `radius` px.
double repeatability(const Keypoints& a, const Keypoints& b, double radius) {
  if (a.px.empty()) return 0.0;
  int hit = 0;
  for (const auto& p : a.px)
    for (const auto& q : b.px)
      if ((p - q).norm() <= radius) {
        ++hit;
        break;
      }
  return static_cast<double>(hit) / static_cast<double>(a.px.size());
}

/// Left half masked out (0), right half allowed (255).
frontend::Mask rightHalfMask(const Image8U& im) {
  frontend::Mask m;
  m.width = im.width;
  m.height = im.height;
  m.pixels.assign(im.pixels.size(), 0);
  for (int y = 0; y < m.height; ++y)
    for (int x = m.width / 2; x < m.width; ++x) m.pixels[static_cast<size_t>(y) * m.width + x] = 255;
  return m;
}

void expectMaskHonoured(const Keypoints& k, const frontend::Mask& m) {
  for (const auto& p : k.px) {
    const int x = std::clamp(static_cast<int>(std::lround(p.x())), 0, m.width - 1);
    const int y = std::clamp(static_cast<int>(std::lround(p.y())), 0, m.height - 1);
    EXPECT_EQ(m.at(x, y), 255) << p.transpose();
  }
}

ExtractorOptions alikedOptions(const std::string& model, const std::string& preprocess, bool descriptors) {
  ExtractorOptions o;
  o.model = model;
  o.models_dir = (t::sharedDir() / "models").string();
  o.preprocess = preprocess;
  o.descriptors = descriptors;
  o.threads = 1;
  return o;
}

TEST(AlikedExtractor, OfficialWeightsOnEurocFrame) {
  DLVINS_REQUIRE_SHARED();
  const Image8U im = eurocFrame(200);
  auto x = make("aliked", alikedOptions("aliked-t16", "letterbox", false));
  EXPECT_EQ(x->name(), "aliked-t16");
  const Keypoints all = x->extract(im, kAll, nullptr);
  ASSERT_GT(all.size(), 300u) << "a textured 752x480 frame has more than 300 DKD maxima above 0.2";
  expectInside(all, im.width, im.height);
  expectBestFirst(all);
  EXPECT_EQ(all.descriptors.rows(), 0) << "descriptors off";
  // The cap keeps the best `cap` of the uncapped result.
  const Keypoints capped = x->extract(im, 300, nullptr);
  ASSERT_EQ(capped.size(), 300u);
  for (size_t i = 0; i < capped.size(); ++i) EXPECT_EQ(capped.px[i], all.px[i]) << i;
  // Deterministic.
  const Keypoints again = x->extract(im, 300, nullptr);
  ASSERT_EQ(again.size(), capped.size());
  for (size_t i = 0; i < capped.size(); ++i) {
    EXPECT_EQ(again.px[i], capped.px[i]);
    EXPECT_EQ(again.scores[i], capped.scores[i]);
  }
  // Mask: only allowed pixels, and still the cap's worth of points in the allowed half.
  const frontend::Mask m = rightHalfMask(im);
  const Keypoints masked = x->extract(im, 100, &m);
  EXPECT_EQ(masked.size(), 100u);
  expectMaskHonoured(masked, m);
}

TEST(AlikedExtractor, LetterboxAndOfficialPreprocessingSeeTheSameKeypoints) {
  DLVINS_REQUIRE_SHARED();
  const Image8U im = eurocFrame(200);
  auto letterbox = make("aliked", alikedOptions("aliked-n16", "letterbox", true));
  auto official = make("aliked", alikedOptions("aliked-n16", "official", true));
  EXPECT_EQ(letterbox->name(), "aliked-n16");
  const Keypoints l = letterbox->extract(im, 400, nullptr);
  const Keypoints o = official->extract(im, 400, nullptr);
  ASSERT_EQ(l.size(), 400u);
  ASSERT_EQ(o.size(), 400u);
  expectInside(o, im.width, im.height);
  expectUnitRows(l, 128);
  expectUnitRows(o, 128);
  // 752 is padded to 768 either way (at the right, or 8 px each side): the same scene points.
  EXPECT_GT(repeatability(o, l, 2.0), 0.6);
}

TEST(AlikedExtractor, DefaultVariantAndWrongFamily) {
  DLVINS_REQUIRE_SHARED();
  auto x = make("aliked", alikedOptions("", "letterbox", false));
  EXPECT_EQ(x->name(), "aliked-n16");
  EXPECT_THROW(make("aliked", alikedOptions("xfeat", "letterbox", false)), InputError);
  EXPECT_THROW(make("aliked", alikedOptions("aliked-n64", "letterbox", false)), InputError);
}

// --- seeded random weights with the official key names -------------------------------------------

StateDict randomDict(const std::vector<std::pair<std::string, std::vector<int64_t>>>& specs, uint64_t seed) {
  torch::manual_seed(static_cast<uint64_t>(seed));
  StateDict d;
  for (const auto& [k, shape] : specs) {
    if (k.find("running_var") != std::string::npos || (k.find(".bn") != std::string::npos && k.ends_with(".weight")))
      d[k] = torch::rand(shape) + 0.5;
    else if (k.find(".bn") != std::string::npos || k.find("running_mean") != std::string::npos)
      d[k] = torch::randn(shape) * 0.1;
    else {
      int64_t fan_in = 1;
      for (size_t i = 1; i < shape.size(); ++i) fan_in *= shape[i];
      d[k] = torch::randn(shape) / std::sqrt(static_cast<double>(std::max<int64_t>(fan_in, 1)));
    }
  }
  return d;
}

/// MagicLeap's SuperPointNet state dict: 12 convolutions (weight + bias).
std::vector<std::pair<std::string, std::vector<int64_t>>> superPointSpecs() {
  const std::vector<std::tuple<std::string, int64_t, int64_t, int64_t>> convs = {
      {"conv1a", 64, 1, 3},    {"conv1b", 64, 64, 3},   {"conv2a", 64, 64, 3},   {"conv2b", 64, 64, 3},
      {"conv3a", 128, 64, 3},  {"conv3b", 128, 128, 3}, {"conv4a", 128, 128, 3}, {"conv4b", 128, 128, 3},
      {"convPa", 256, 128, 3}, {"convPb", 65, 256, 1},  {"convDa", 256, 128, 3}, {"convDb", 256, 256, 1}};
  std::vector<std::pair<std::string, std::vector<int64_t>>> s;
  for (const auto& [n, o, i, k] : convs) {
    s.push_back({n + ".weight", {o, i, k, k}});
    s.push_back({n + ".bias", {o}});
  }
  return s;
}

fs::path randomModelsDir() {
  static const fs::path dir = [] {
    const fs::path d = t::makeTempDir("learned_models");
    fs::create_directories(d / "superpoint");
    fs::create_directories(d / "raco");
    saveCheckpoint(randomDict(superPointSpecs(), 3), d / "superpoint/superpoint_v1.pth");
    std::vector<std::pair<std::string, std::vector<int64_t>>> raco;
    for (const auto& s : racoTensorSpecs(false)) raco.push_back({"model." + s.key, s.shape});
    saveCheckpoint(randomDict(raco, 5), d / "raco/raco.pth");
    return d;
  }();
  return dir;
}

/// A synthetic textured 160x120 image (smooth blobs + edges), enough for random networks.
Image8U syntheticImage(int w = 160, int h = 120) {
  Image8U im;
  im.width = w;
  im.height = h;
  im.pixels.resize(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double v = 128 + 60 * std::sin(x * 0.21) * std::cos(y * 0.17) + ((x / 20 + y / 15) % 2 ? 40 : -40);
      im.pixels[static_cast<size_t>(y) * w + x] = static_cast<uint8_t>(std::clamp(v, 0.0, 255.0));
    }
  return im;
}

ExtractorOptions randomOptions(bool descriptors) {
  ExtractorOptions o;
  o.models_dir = randomModelsDir().string();
  o.descriptors = descriptors;
  o.threads = 1;
  return o;
}

TEST(SuperPointExtractor, RandomOfficialLayoutWeights) {
  const Image8U im = syntheticImage(150, 100);  // padded to 152 x 104
  auto x = make("superpoint", randomOptions(true));
  EXPECT_EQ(x->name(), "superpoint");
  const Keypoints all = x->extract(im, kAll, nullptr);
  ASSERT_GT(all.size(), 20u);
  expectInside(all, im.width, im.height);
  expectBestFirst(all);
  expectUnitRows(all, 256);
  const Keypoints capped = x->extract(im, 10, nullptr);
  ASSERT_EQ(capped.size(), 10u);
  for (size_t i = 0; i < capped.size(); ++i) {
    EXPECT_EQ(capped.px[i], all.px[i]);
    EXPECT_TRUE(capped.descriptors.row(static_cast<Eigen::Index>(i))
                    .isApprox(all.descriptors.row(static_cast<Eigen::Index>(i)), 1e-5f));
  }
  const frontend::Mask m = rightHalfMask(im);
  const Keypoints masked = x->extract(im, kAll, &m);
  ASSERT_GT(masked.size(), 0u);
  expectMaskHonoured(masked, m);
  // The LK path: no descriptor head, the same keypoints.
  auto lk = make("superpoint", randomOptions(false));
  const Keypoints k = lk->extract(im, kAll, nullptr);
  EXPECT_EQ(k.descriptors.rows(), 0);
  ASSERT_EQ(k.size(), all.size());
  for (size_t i = 0; i < k.size(); ++i) EXPECT_EQ(k.px[i], all.px[i]);
}

TEST(RacoExtractor, RandomOfficialLayoutWeightsGiveCovariances) {
  const Image8U im = syntheticImage();
  auto x = make("raco", randomOptions(false));
  EXPECT_EQ(x->name(), "raco");
  const Keypoints all = x->extract(im, kAll, nullptr);
  ASSERT_GT(all.size(), 20u);
  expectInside(all, im.width, im.height);
  expectBestFirst(all);
  EXPECT_EQ(all.descriptors.rows(), 0);
  ASSERT_EQ(all.covariances.size(), all.size());
  for (const auto& c : all.covariances) {
    EXPECT_NEAR(c(0, 1), c(1, 0), 1e-5f * (1 + std::abs(c(0, 1))));
    EXPECT_GT(c(0, 0), 0.0f);
    EXPECT_GT(c(0, 0) * c(1, 1) - c(0, 1) * c(1, 0), 0.0f) << "a Cholesky product is positive definite";
  }
  const Keypoints capped = x->extract(im, 15, nullptr);
  ASSERT_EQ(capped.size(), 15u);
  for (size_t i = 0; i < capped.size(); ++i) EXPECT_EQ(capped.px[i], all.px[i]);
  const frontend::Mask m = rightHalfMask(im);
  const Keypoints masked = x->extract(im, kAll, &m);
  ASSERT_GT(masked.size(), 0u);
  expectMaskHonoured(masked, m);
}

TEST(RacoExtractor, DescriptorsComeFromAlikedN16) {
  DLVINS_REQUIRE_SHARED();  // aliked-n16.pth from ../shared/models (the fallback root)
  const Image8U im = syntheticImage();
  auto x = make("raco", randomOptions(true));
  const Keypoints k = x->extract(im, 50, nullptr);
  ASSERT_EQ(k.size(), 50u);
  expectUnitRows(k, 128);
  EXPECT_EQ(k.covariances.size(), k.size());
}

TEST(LearnedExtractors, MissingModelNamesTheFileAndTheDownload) {
  ExtractorOptions o;
  o.models_dir = t::makeTempDir("no_learned_models").string();
  o.descriptors = false;
  try {
    make("raco", o);
    GTEST_SKIP() << "a raco.pth exists in a fallback root";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("raco.pth"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("github.com/cvg/RaCo"));
  }
  try {
    make("superpoint", o);
    GTEST_SKIP() << "a superpoint_v1.pth exists in a fallback root";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("superpoint_v1.pth"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("magicleap/SuperPointPretrainedNetwork"));
  }
}

}  // namespace
}  // namespace dlvins::dnn
