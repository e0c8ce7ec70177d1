// RaCo in LibTorch with seeded random weights under the official checkpoint names and shapes
// (the official raco.pth cannot be had offline), written with saveCheckpoint and loaded back:
// loading and key/shape errors, output shapes, symmetric positive definite covariances that equal
// the official dense covariance head read at the keypoints, determinism, the keypoint cap, the
// ranker, and ALIKED descriptors at RaCo's keypoints.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>
#include <gtest/gtest.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/aliked.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/raco.h"
#include "dlvins/io/image_io.h"
#include "support/test_paths.h"

namespace dlvins::dnn {
namespace {

namespace fs = std::filesystem;

StateDict randomDict(const std::vector<TensorSpec>& specs, const std::string& prefix, uint64_t seed) {
  torch::manual_seed(seed);
  StateDict d;
  for (const auto& s : specs) {
    const auto& k = s.key;
    const bool bn = k.find(".bn") != std::string::npos;
    if (k.find("running_var") != std::string::npos)
      d[prefix + k] = torch::rand(s.shape) + 0.5;
    else if (bn && k.ends_with(".weight"))
      d[prefix + k] = torch::rand(s.shape) + 0.5;
    else if (bn)
      d[prefix + k] = torch::randn(s.shape) * 0.1;
    else {
      int64_t fan_in = 1;
      for (std::size_t i = 1; i < s.shape.size(); ++i) fan_in *= s.shape[i];
      d[prefix + k] = torch::randn(s.shape) / std::sqrt(static_cast<double>(std::max<int64_t>(fan_in, 1)));
    }
  }
  return d;
}

/// A seeded official-layout checkpoint on disk.
fs::path racoFile(bool ranker) {
  static const fs::path dir = testing::makeTempDir("raco");
  const auto file = dir / (ranker ? "raco_ranker.pth" : "raco.pth");
  if (!fs::exists(file)) saveCheckpoint(randomDict(racoTensorSpecs(ranker), "model.", 11), file);
  return file;
}

const Raco& racoNet() {
  static const Raco net(loadCheckpoint(racoFile(true)), racoFile(true), /*ranker*/ true);
  return net;
}

/// A 256x320 crop of a real EuRoC frame as a [1, 3, H, W] batch in [0, 1] (or a smooth pattern
/// without ../shared).
torch::Tensor image() {
  static const torch::Tensor t = [] {
    const auto dir = testing::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data";
    if (testing::sharedDir().empty() || !fs::exists(dir)) {
      const auto y = at::arange(256, torch::kFloat32).view({256, 1}),
                 x = at::arange(320, torch::kFloat32).view({1, 320});
      return (0.5 + 0.4 * at::sin(x / 7.0) * at::cos(y / 5.0)).expand({1, 3, 256, 320}).contiguous();
    }
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir)) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    const auto img = io::readGrayImage(files[100]);
    auto g = torch::from_blob(const_cast<std::uint8_t*>(img.pixels.data()), {img.height, img.width}, torch::kUInt8)
                 .to(torch::kFloat32)
                 .div(255.0);
    return g.narrow(0, 100, 256).narrow(1, 200, 320).expand({1, 3, 256, 320}).contiguous();
  }();
  return t;
}

TEST(RacoCheckpoint, OfficialLayoutLoadsAndBadKeysFailNamingThem) {
  const auto dict = loadCheckpoint(racoFile(false));
  EXPECT_NO_THROW(Raco(dict, racoFile(false)));
  // The ranker's weights are needed only when asked for.
  try {
    Raco(dict, racoFile(false), true);
    FAIL() << "ranker built without its weights";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "model.ranker_head.0.conv1.weight");
  }
  auto missing = dict;
  missing.erase("model.covariance_estimator_head.2.weight");
  try {
    Raco(missing, "raco.pth");
    FAIL() << "missing key accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "model.covariance_estimator_head.2.weight");
    EXPECT_NE(std::string(e.what()).find("raco.pth"), std::string::npos);
  }
  auto wrong = dict;
  wrong["model.conv3.weight"] = torch::zeros({32, 64, 1, 1});  // ALIKED's 1x1 instead of RaCo's 3x3
  try {
    Raco(wrong, "raco.pth");
    FAIL() << "wrong shape accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "model.conv3.weight");
    EXPECT_NE(std::string(e.what()).find("[32, 64, 3, 3]"), std::string::npos) << e.what();
  }
  // Without the "model." prefix (a bare RacoModel state_dict) the prefix is given as "".
  StateDict bare;
  for (const auto& [k, v] : dict) bare[k.substr(6)] = v;
  EXPECT_NO_THROW(Raco(bare, "bare.pth", false, ""));
  EXPECT_THROW(Raco(bare, "bare.pth"), InputError);
}

TEST(Raco, OutputsHaveTheirShapesAndCovariancesAreSymmetricPositiveDefinite) {
  const auto& net = racoNet();
  RacoRunOptions o;
  o.descriptors = false;
  o.max_keypoints = 200;
  const auto out = net.forward(image(), o);
  ASSERT_EQ(out.size(), 1u);
  const auto& f = out[0];
  const int64_t n = f.keypoints.size(0);
  EXPECT_GT(n, 100);
  EXPECT_LE(n, 200);
  EXPECT_EQ(f.scores.sizes().vec(), (std::vector<int64_t>{n}));
  EXPECT_EQ(f.covariances.sizes().vec(), (std::vector<int64_t>{n, 2, 2}));
  EXPECT_FALSE(f.descriptors.defined());
  // Scores are probabilities of a softmax over the image.
  EXPECT_GT(f.scores.min().item<float>(), 0.f);
  EXPECT_LT(f.scores.sum().item<float>(), 1.f);
  const auto c = f.covariances;
  EXPECT_TRUE(at::allclose(c, c.transpose(1, 2)));
  const auto a = c.select(1, 0).select(1, 0), b = c.select(1, 0).select(1, 1), d = c.select(1, 1).select(1, 1);
  EXPECT_GT(a.min().item<float>(), 0.f);
  EXPECT_GT((a * d - b * b).min().item<float>(), 0.f);  // det > 0 with a > 0: both eigenvalues positive
  // Keypoints inside the image, best first.
  EXPECT_GE(f.keypoints.min().item<float>(), -1.f);
  EXPECT_LE(f.keypoints.select(1, 0).max().item<float>(), 320.f);
  EXPECT_TRUE(at::equal(f.scores, std::get<0>(at::sort(f.scores, 0, true))));
}

TEST(Raco, WindowedCovarianceHeadEqualsTheDenseOfficialHead) {
  c10::InferenceMode guard;
  const auto& net = racoNet();
  const auto img = image().narrow(2, 0, 64).narrow(3, 0, 96).contiguous();
  const auto dense = net.encode(img);
  // Points inside, on the border and in the corners (where reflect padding matters).
  const auto kp =
      torch::tensor({10.3f, 20.7f, 0.f, 0.f, 95.f, 63.f, 0.4f, 33.2f, 94.6f, 1.5f, 47.f, 62.8f, 2.2f, 61.1f})
          .view({7, 2});
  const auto cov = net.covariances(dense, 0, kp, {});
  // Official: the dense head, softplus on the diagonal factors, bilinear with border padding.
  auto maps = net.denseCholeskyMaps(dense)[0];
  maps = at::stack({at::softplus(maps[0]), maps[1], at::softplus(maps[2])}, 0);
  const auto g = at::stack({kp.select(1, 0) / 95.0 * 2 - 1, kp.select(1, 1) / 63.0 * 2 - 1}, 1).view({1, 1, 7, 2});
  const auto l = at::grid_sampler(maps.unsqueeze(0), g, 0, /*border*/ 1, true).view({3, 7});
  for (int i = 0; i < 7; ++i) {
    const double l11 = l[0][i].item<float>(), l21 = l[1][i].item<float>(), l22 = l[2][i].item<float>();
    EXPECT_NEAR(cov[i][0][0].item<float>(), l11 * l11, 1e-4 * (1 + l11 * l11)) << i;
    EXPECT_NEAR(cov[i][0][1].item<float>(), l11 * l21, 1e-4 * (1 + std::abs(l11 * l21))) << i;
    EXPECT_NEAR(cov[i][1][1].item<float>(), l21 * l21 + l22 * l22, 1e-4 * (1 + l21 * l21 + l22 * l22)) << i;
  }
}

TEST(Raco, DeterministicCappedAndRanked) {
  const auto& net = racoNet();
  RacoRunOptions o;
  o.descriptors = false;
  o.max_keypoints = 150;
  const auto a = net.forward(image(), o), b = net.forward(image(), o);
  EXPECT_TRUE(at::equal(a[0].keypoints, b[0].keypoints));
  EXPECT_TRUE(at::equal(a[0].covariances, b[0].covariances));
  o.max_keypoints = 40;
  const auto c = net.forward(image(), o);
  ASSERT_EQ(c[0].keypoints.size(0), 40);
  // The 40 are among the 150 (the cap keeps the most probable).
  EXPECT_LT(std::get<0>(at::cdist(c[0].keypoints, a[0].keypoints, 2.0, 2).min(1)).max().item<float>(), 1e-4);
  // With the ranker the order follows the ranker scores; the set stays the same.
  o.max_keypoints = 150;
  o.ranker = true;
  const auto r = net.forward(image(), o);
  ASSERT_EQ(r[0].ranker_scores.size(0), r[0].keypoints.size(0));
  EXPECT_TRUE(at::equal(r[0].ranker_scores, std::get<0>(at::sort(r[0].ranker_scores, 0, true))));
  EXPECT_LT(std::get<0>(at::cdist(r[0].keypoints, a[0].keypoints, 2.0, 2).min(1)).max().item<float>(), 1e-4);
  // The allowed mask keeps keypoints out of the left half.
  auto allowed = torch::ones({1, 256, 320}, torch::kBool);
  allowed.narrow(2, 0, 160).fill_(false);
  o.ranker = false;
  o.allowed = allowed;
  const auto m = net.forward(image(), o);
  EXPECT_GT(m[0].keypoints.size(0), 20);
  EXPECT_GE(m[0].keypoints.select(1, 0).min().item<float>(), 159.f);
  // An even NMS window is rejected, as officially.
  o.nms_size = 4;
  EXPECT_THROW(net.forward(image(), o), InputError);
}

// The portable kernels (plain ATen ops: what a CUDA device runs) give RaCo's outputs of the CPU
// fast kernels: the same keypoints, probabilities and covariances up to float rounding.
TEST(Raco, PortableKernelsEqualTheFastOnes) {
  const auto& net = racoNet();
  RacoRunOptions o;
  o.descriptors = false;
  o.max_keypoints = 150;
  o.ranker = true;
  const auto fast = net.forward(image(), o);
  setPortableKernels(true);
  const auto portable = net.forward(image(), o);
  setPortableKernels(false);
  const int64_t n = fast[0].keypoints.size(0);
  ASSERT_GT(n, 100);
  ASSERT_EQ(portable[0].keypoints.size(0), n);
  // The same keypoints (near-equal probabilities may swap places in the order).
  const auto [dist, j] = at::cdist(portable[0].keypoints, fast[0].keypoints, 2.0, /*exact*/ 2).min(1);
  EXPECT_LT(dist.max().item<float>(), 1e-2);
  const auto matched = [&](const torch::Tensor& t) { return t.index_select(0, j); };
  EXPECT_TRUE(at::allclose(portable[0].scores, matched(fast[0].scores), 1e-3, 1e-7));
  EXPECT_TRUE(at::allclose(portable[0].covariances, matched(fast[0].covariances), 1e-3, 1e-5));
  EXPECT_TRUE(at::allclose(portable[0].ranker_scores, matched(fast[0].ranker_scores), 1e-3, 1e-5));
}

TEST(Raco, AlikedDescribesRacoKeypoints) {
  const auto& net = racoNet();
  const Aliked aliked("aliked-n16", randomDict(alikedTensorSpecs(alikedConfig("aliked-n16")), "", 5), "aliked.pth");
  RacoRunOptions o;
  o.max_keypoints = 100;
  EXPECT_THROW(net.forward(image(), o), InputError);  // descriptors without a describer
  const auto f = net.forward(image(), o, &aliked);
  const int64_t n = f[0].keypoints.size(0);
  ASSERT_GT(n, 50);
  EXPECT_EQ(f[0].descriptors.sizes().vec(), (std::vector<int64_t>{n, 128}));
  EXPECT_LT((f[0].descriptors.norm(2, 1) - 1).abs().max().item<float>(), 1e-5);
  // They are ALIKED's own SDDH descriptors at those points.
  const auto dense = aliked.encode(image());
  EXPECT_TRUE(at::allclose(f[0].descriptors, aliked.describe(dense, 0, f[0].keypoints, {}), 1e-5, 1e-6));
  // A batch of two: each image gets its own result.
  const auto two = net.forward(at::cat({image().flip(3), image()}), o, &aliked);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_TRUE(at::allclose(two[1].keypoints, f[0].keypoints, 1e-4, 1e-3));
}

}  // namespace
}  // namespace dlvins::dnn
