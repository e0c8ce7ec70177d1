// ALIKED in LibTorch: official checkpoints load (key names, shapes, element counts of
// ../shared/models/PROVENANCE.md), wrong checkpoints fail naming the key, the fast paths equal the
// literal official computations, DKD follows its published definition, and the real weights give
// repeatable keypoints whose descriptor matches obey the EuRoC stereo epipolar geometry.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>
#include <gtest/gtest.h>

#include "dlvins/camera/camera_yaml.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/aliked.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/vector_clones.h"
#include "dlvins/io/image_io.h"
#include "support/euroc_stereo.h"
#include "support/test_paths.h"

namespace dlvins::dnn {
namespace {

namespace fs = std::filesystem;

fs::path modelFile(const std::string& name) {
  return testing::sharedDir() / "models/aliked/libtorch_plain" / (name + ".plain.pth");
}
fs::path eurocDir() { return testing::eurocClipMav0(); }

std::vector<fs::path> frames(const std::string& cam) {
  std::vector<fs::path> f;
  for (const auto& e : fs::directory_iterator(eurocDir() / cam / "data")) f.push_back(e.path());
  std::sort(f.begin(), f.end());
  return f;
}

/// The official demo's input: grey -> 3 channels, /255, edge-replicated to multiples of 32 with the
/// padding split evenly (InputPadder). Returns the tensor and the image's region in it.
std::pair<torch::Tensor, ImageRegion> toInput(const Image8U& img) {
  auto t = torch::from_blob(const_cast<std::uint8_t*>(img.pixels.data()), {1, 1, img.height, img.width}, torch::kUInt8)
               .to(torch::kFloat32)
               .div(255.0);
  const int pw = (32 - img.width % 32) % 32, ph = (32 - img.height % 32) % 32;
  t = at::replication_pad2d(t, {pw / 2, pw - pw / 2, ph / 2, ph - ph / 2});
  return {t.expand({1, 3, -1, -1}).contiguous(), ImageRegion{pw / 2, ph / 2, img.width, img.height}};
}

const Aliked& realModel(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Aliked>> cache;
  auto& m = cache[name];
  if (!m) m = std::make_unique<Aliked>(name, loadCheckpoint(modelFile(name)), modelFile(name));
  return *m;
}

/// Euclidean distances between the rows of a and b (exact, unlike cdist's matrix-product mode).
torch::Tensor pairwiseDistances(const torch::Tensor& a, const torch::Tensor& b) {
  return at::cdist(a, b, 2.0, /*donot_use_mm_for_euclid_dist*/ 2);
}

/// Seeded random weights with the official names and shapes (BN at identity statistics).
StateDict randomDict(const AlikedConfig& cfg, uint64_t seed) {
  torch::manual_seed(seed);
  StateDict d;
  for (const auto& s : alikedTensorSpecs(cfg)) {
    const auto& k = s.key;
    if (k.find("running_var") != std::string::npos || (k.find(".bn") != std::string::npos && k.ends_with(".weight")))
      d[k] = torch::ones(s.shape);
    else if (k.find("running_mean") != std::string::npos || k.find(".bn") != std::string::npos)
      d[k] = torch::zeros(s.shape);
    else {
      int64_t fan_in = 1;
      for (std::size_t i = 1; i < s.shape.size(); ++i) fan_in *= s.shape[i];
      d[k] = torch::randn(s.shape) / std::sqrt(static_cast<double>(std::max<int64_t>(fan_in, 1)));
    }
  }
  return d;
}

// ---------------------------------------------------------------------------------------------
// Checkpoints

TEST(AlikedCheckpoint, OfficialKeysShapesAndElementCountsMatchProvenance) {
  DLVINS_REQUIRE_SHARED();
  // Elements including BN buffers, from ../shared/models/PROVENANCE.md.
  const std::map<std::string, int64_t> provenance = {
      {"aliked-n16", 678324}, {"aliked-n16rot", 678324}, {"aliked-n32", 980468}, {"aliked-t16", 192588}};
  for (const auto& [name, elements] : provenance) {
    const auto dict = loadCheckpoint(modelFile(name));
    EXPECT_EQ(dict.size(), 76u) << name;
    const auto specs = alikedTensorSpecs(alikedConfig(name));
    int64_t total = 0;
    for (const auto& [k, v] : dict) total += v.numel();
    EXPECT_EQ(total, elements) << name;
    for (const auto& s : specs) {
      ASSERT_TRUE(dict.count(s.key)) << name << " lacks " << s.key;
      EXPECT_EQ(dict.at(s.key).sizes().vec(), s.shape) << name << " " << s.key;
    }
    // What the network does not read is only BatchNorm's counters.
    std::size_t extra = 0;
    for (const auto& [k, v] : dict)
      if (std::none_of(specs.begin(), specs.end(), [&](const TensorSpec& s) { return s.key == k; })) {
        EXPECT_TRUE(k.ends_with("num_batches_tracked")) << k;
        ++extra;
      }
    EXPECT_EQ(extra, 8u) << name;  // 8 BatchNorm layers
    EXPECT_NO_THROW(Aliked(name, dict, modelFile(name))) << name;
  }
}

TEST(AlikedCheckpoint, WrongModelOrMissingKeyFailsNamingTheKey) {
  DLVINS_REQUIRE_SHARED();
  const auto t16 = loadCheckpoint(modelFile("aliked-t16"));
  try {
    Aliked("aliked-n16", t16, modelFile("aliked-t16"));
    FAIL() << "t16 weights accepted as n16";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "block1.conv1.weight");
    EXPECT_NE(std::string(e.what()).find("aliked-t16.plain.pth"), std::string::npos) << e.what();
  }
  // n16 and n32 differ only in the descriptor head's sample count M.
  const auto n16 = loadCheckpoint(modelFile("aliked-n16"));
  try {
    Aliked("aliked-n32", n16, modelFile("aliked-n16"));
    FAIL() << "n16 weights accepted as n32";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "desc_head.offset_conv.0.weight");
  }
  auto missing = n16;
  missing.erase("block3.conv2.offset_conv.bias");
  try {
    Aliked("aliked-n16", missing, "x.pth");
    FAIL() << "missing key accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "block3.conv2.offset_conv.bias");
  }
  EXPECT_THROW(alikedConfig("aliked-x99"), InputError);
}

// ---------------------------------------------------------------------------------------------
// Building blocks against their definitions

TEST(AlikedOps, DeformableConvWithZeroOrIntegerOffsetsIsAShiftedConvolution) {
  c10::InferenceMode guard;
  torch::manual_seed(3);
  const auto x = torch::randn({2, 5, 9, 11});
  const auto w = torch::randn({4, 5, 3, 3});
  const auto b = torch::randn({4});
  const auto zero = torch::zeros({2, 18, 9, 11});
  EXPECT_TRUE(at::allclose(deformConv3x3(x, zero, w, b), at::conv2d(x, w, b, {1, 1}, {1, 1}), 1e-4, 1e-4));
  // Every tap displaced by (dy, dx) = (1, -2): a valid convolution of the zero-padded input read
  // one row down and two columns left (torchvision samples zero outside the map).
  const auto xp = at::constant_pad_nd(x, {3, 3, 3, 3}, 0.0);
  const auto window = [&](int64_t sy, int64_t sx) { return xp.narrow(2, 2 + sy, 11).narrow(3, 2 + sx, 13); };
  auto off = torch::zeros({2, 9, 2, 9, 11});
  off.select(2, 0).fill_(1.0);
  off.select(2, 1).fill_(-2.0);
  EXPECT_TRUE(
      at::allclose(deformConv3x3(x, off.view({2, 18, 9, 11}), w, b), at::conv2d(window(1, -2), w, b), 1e-4, 1e-4));
  // The channels-last im2col path equals the grid_sample one on random offsets.
  DeformUnit u;
  u.main = {w, b, 1};
  u.prepare();
  const auto rnd = torch::randn({2, 18, 9, 11}) * 3;
  EXPECT_TRUE(
      at::allclose(deformConv3x3ChannelsLast(x, rnd, u.weight_cols, b), deformConv3x3(x, rnd, w, b), 1e-4, 1e-4));
  // A half-pixel offset to the right averages the two neighbouring samples (bilinear).
  auto half = torch::zeros({2, 9, 2, 9, 11});
  half.select(2, 1).fill_(0.5);
  EXPECT_TRUE(at::allclose(deformConv3x3(x, half.view({2, 18, 9, 11}), w, b),
                           at::conv2d((window(0, 0) + window(0, 1)) / 2, w, b), 1e-4, 1e-4));
}

TEST(AlikedOps, LoopNmsEqualsTheOfficialOpSequence) {
  c10::InferenceMode guard;
  torch::manual_seed(8);
  // Quantised random scores make ties (plateaus) common, the case the iterations exist for.
  const auto s = at::round(torch::rand({2, 1, 37, 53}) * 12) / 12;
  for (int r : {1, 2, 3}) EXPECT_TRUE(at::equal(simpleNms(s, r), simpleNmsReference(s, r))) << r;
  const auto smooth = torch::rand({1, 1, 64, 80});
  EXPECT_TRUE(at::equal(simpleNms(smooth, 2), simpleNmsReference(smooth, 2)));
}

TEST(AlikedOps, FastSeluEqualsAtenSelu) {
  c10::InferenceMode guard;
  torch::manual_seed(12);
  // Wide range (saturation below -87, exact zero, tiny magnitudes), an odd length for the scalar
  // tail, and a channels-last map.
  auto x =
      at::cat({torch::randn({10001}) * 4, torch::linspace(-120, 30, 997), torch::tensor({0.f, -1e-8f, 1e-8f, -0.f})});
  auto m = torch::randn({1, 6, 9, 11}).contiguous(at::MemoryFormat::ChannelsLast);
  // Every vector width this CPU has (16 AVX-512, 8 AVX2, 4 baseline; vector_clones.h).
  for (const int lanes : {16, 8, 4}) {
    const int used = setVectorLanes(lanes);
    auto y = x.clone();
    seluInPlaceFast(y);
    EXPECT_TRUE(at::allclose(y, at::selu(x), 1e-6, 1e-7)) << used << " lanes";
    auto n = m.clone();
    seluInPlaceFast(n);
    EXPECT_TRUE(at::allclose(n, at::selu(m), 1e-6, 1e-7)) << used << " lanes";
  }
  setVectorLanes(0);
}

// The score head's planar 3x3 stack (SELU first, SELU between, a sigmoid last) against ATen's
// convolutions, at every vector width, on a width that ends inside a vector.
TEST(AlikedOps, SmallConvStackEqualsAtenLayers) {
  c10::InferenceMode guard;
  torch::manual_seed(15);
  const auto unit = [](int64_t o, int64_t i) {
    return ConvUnit{torch::randn({o, i, 3, 3}) * 0.3, torch::randn({o}) * 0.1, 1};
  };
  const ConvUnit a = unit(4, 8), b = unit(4, 4), c = unit(1, 4);
  const auto x = torch::randn({2, 8, 37, 53}).contiguous(at::MemoryFormat::ChannelsLast);
  auto ref = at::selu(x);
  ref = at::selu(at::conv2d(ref, a.weight, a.bias, 1, 1));
  ref = at::selu(at::conv2d(ref, b.weight, b.bias, 1, 1));
  ref = at::sigmoid(at::conv2d(ref, c.weight, c.bias, 1, 1));
  for (const int lanes : {16, 8, 4}) {
    const int used = setVectorLanes(lanes);
    const auto got = smallConvStack(x, {&a, &b, &c});
    ASSERT_EQ(got.sizes(), ref.sizes());
    EXPECT_LT((got - ref).abs().max().item<float>(), 1e-5f) << used << " lanes";
  }
  setVectorLanes(0);
}

TEST(AlikedOps, OnePassUpsampleAddEqualsUpsampleBilinear) {
  c10::InferenceMode guard;
  torch::manual_seed(13);
  auto acc = torch::randn({2, 5, 30, 46}).contiguous(at::MemoryFormat::ChannelsLast);
  const auto a = torch::randn({2, 5, 15, 23}), b = torch::randn({2, 5, 4, 6});
  const auto expected = acc + at::upsample_bilinear2d(a, {30, 46}, true) + at::upsample_bilinear2d(b, {30, 46}, true);
  addUpsampled(acc, {a, b});
  // Values are O(1): a few float roundings of the larger terms.
  EXPECT_TRUE(at::allclose(acc, expected, 1e-5, 1e-5)) << (acc - expected).abs().max().item<float>();
}

TEST(AlikedOps, BilinearSamplingAtIntegerPositionsIsADirectLookup) {
  c10::InferenceMode guard;
  torch::manual_seed(4);
  const auto map = torch::randn({6, 7, 10});
  const auto xy = torch::tensor({0.f, 0.f, 9.f, 6.f, 3.f, 2.f, 5.f, 4.f}).view({4, 2});
  const auto s = sampleBilinear(map, xy);
  for (int i = 0; i < 4; ++i) {
    const auto x = static_cast<int64_t>(xy[i][0].item<float>()), y = static_cast<int64_t>(xy[i][1].item<float>());
    EXPECT_TRUE(at::allclose(s[i], map.select(2, x).select(1, y), 1e-6, 1e-6)) << i;
  }
  // Outside the map reads zero; halfway between two pixels, their mean.
  EXPECT_NEAR(sampleBilinear(map, torch::tensor({-1.f, 3.f}).view({1, 2})).abs().max().item<float>(), 0.f, 1e-7);
  const auto mid = sampleBilinear(map, torch::tensor({2.5f, 3.f}).view({1, 2}))[0];
  EXPECT_TRUE(at::allclose(mid, (map.select(2, 2).select(1, 3) + map.select(2, 3).select(1, 3)) / 2, 1e-5, 1e-6));
}

TEST(AlikedDkd, SoftArgmaxRefinementFollowsTheDefinitionAndRecoversASubPixelPeak) {
  DLVINS_REQUIRE_SHARED();
  c10::InferenceMode guard;
  const auto& net = realModel("aliked-t16");
  AlikedDense dense;
  dense.height = 40;
  dense.width = 48;
  // A Gaussian blob peaked between pixels, plus a second, weaker one.
  const double px = 20.3, py = 15.6, sigma = 1.2;
  auto s = torch::zeros({1, 1, 40, 48});
  auto a = s.accessor<float, 4>();
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 48; ++x) {
      a[0][0][y][x] =
          static_cast<float>(0.9 * std::exp(-((x - px) * (x - px) + (y - py) * (y - py)) / (2 * sigma * sigma)) +
                             0.5 * std::exp(-((x - 35.0) * (x - 35.0) + (y - 30.0) * (y - 30.0)) / 2.0));
    }
  dense.score = s;
  DkdOptions opt;
  opt.scores_th = 0.2f;
  const auto [kp, sc] = net.detect(dense, 0, opt, {}, {});
  ASSERT_EQ(kp.size(0), 2);
  // Expected keypoint from the published definition: integer maximum + softmax(s / 0.1)-weighted
  // mean offset over the 5x5 window, computed here in double.
  const int ix = 20, iy = 16;
  double sw = 0, sx = 0, sy = 0, mx = -1;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) mx = std::max<double>(mx, a[0][0][iy + dy][ix + dx]);
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) {
      const double w = std::exp((a[0][0][iy + dy][ix + dx] - mx) / 0.1);
      sw += w;
      sx += w * dx;
      sy += w * dy;
    }
  EXPECT_NEAR(kp[0][0].item<float>(), ix + sx / sw, 1e-4);
  EXPECT_NEAR(kp[0][1].item<float>(), iy + sy / sw, 1e-4);
  // ...which is closer to the true peak than the integer maximum.
  const double err = std::hypot(kp[0][0].item<float>() - px, kp[0][1].item<float>() - py);
  EXPECT_LT(err, std::hypot(ix - px, iy - py));
  EXPECT_LT(err, 0.25);
  // The score is the map read bilinearly at the refined keypoint; the second blob comes second.
  EXPECT_NEAR(kp[1][0].item<float>(), 35.0, 1e-3);
  EXPECT_NEAR(kp[1][1].item<float>(), 30.0, 1e-3);
  EXPECT_GT(sc[0].item<float>(), sc[1].item<float>());
  // A peak within `radius` of the border is removed; the allowed mask removes the rest.
  auto allowed = torch::ones({1, 40, 48}, torch::kBool);
  allowed.narrow(2, 0, 30).fill_(false);
  const auto masked = net.detect(dense, 0, opt, {}, allowed);
  ASSERT_EQ(masked.first.size(0), 1);
  EXPECT_NEAR(masked.first[0][0].item<float>(), 35.0, 1e-3);
}

// ---------------------------------------------------------------------------------------------
// Real weights on real frames

struct RealFrames : ::testing::Test {
  void SetUp() override {
    if (testing::sharedDir().empty()) GTEST_SKIP() << "../shared not found";
    const auto c0 = frames("cam0"), c1 = frames("cam1");
    std::tie(left, region) = toInput(io::readGrayImage(c0[100]));
    right = toInput(io::readGrayImage(c1[100])).first;
  }
  torch::Tensor left, right;
  ImageRegion region;
};

TEST_F(RealFrames, FastPathsEqualTheOfficialDenseComputation) {
  c10::InferenceMode guard;
  for (const std::string name : {"aliked-t16", "aliked-n32"}) {
    const auto& net = realModel(name);
    const auto dense = net.encode(left);
    EXPECT_TRUE(at::allclose(dense.score, net.denseScoreMap(dense), 1e-4, 1e-5)) << name;
    DkdOptions dkd;
    dkd.top_k = 300;
    const auto [kp, sc] = net.detect(dense, 0, dkd, region, {});
    ASSERT_EQ(kp.size(0), 300) << name;
    const auto fast = net.describe(dense, 0, kp, region);
    // The official path: SDDH on the unpadded dense map, keypoints in its frame.
    const auto fmap =
        net.denseFeatureMap(dense)[0].narrow(1, region.y0, region.height).narrow(2, region.x0, region.width);
    const auto origin = torch::tensor({static_cast<float>(region.x0), static_cast<float>(region.y0)});
    const auto ref = net.describeDense(fmap.contiguous(), kp - origin);
    EXPECT_LT((fast - ref).abs().max().item<float>(), 1e-4) << name;
    EXPECT_NEAR(fast.norm(2, 1).min().item<float>(), 1.f, 1e-5);
    // SDDH's sampler at integer positions is a direct lookup of the normalised concatenation;
    // positions off the image read zero.
    auto pix = at::stack({at::randint(region.x0 - 3, region.x0 + region.width + 3, {500}, torch::kLong),
                          at::randint(0, region.height, {500}, torch::kLong)},
                         1);
    const auto direct = net.pixelFeatures(dense, 0, pix, region);
    EXPECT_LT((net.sampleFeatures(dense, 0, pix.to(torch::kFloat32), region) - direct).abs().max().item<float>(), 1e-5);
    const auto full = net.denseFeatureMap(dense)[0];
    const auto inside = pix.select(1, 0).clamp(region.x0, region.x0 + region.width - 1);
    const auto lookup = full.index({torch::indexing::Slice(), pix.select(1, 1), inside}).t();
    const auto in = ((pix.select(1, 0) >= region.x0) & (pix.select(1, 0) < region.x0 + region.width)).unsqueeze(1);
    EXPECT_LT((direct - lookup * in).abs().max().item<float>(), 1e-5);
  }
}

// The portable kernels (plain ATen ops: what a CUDA device runs) against the CPU fast kernels
// (oneDNN on channels-last data, our loops), on a real stereo batch: the same dense outputs up to
// float rounding, the same strongest keypoints and descriptors.
TEST_F(RealFrames, PortableKernelsEqualTheFastOnes) {
  c10::InferenceMode guard;
  const auto& net = realModel("aliked-t16");
  const auto batch = at::cat({left, right});
  const auto fast = net.encode(batch);
  setPortableKernels(true);
  const auto portable = net.encode(batch);
  setPortableKernels(false);
  ASSERT_FALSE(portableKernels());
  const auto rel = [](const torch::Tensor& a, const torch::Tensor& b) {
    return (a - b).abs().max().item<double>() / b.abs().max().item<double>();
  };
  EXPECT_LT(rel(portable.score, fast.score), 1e-4);
  EXPECT_LT(rel(portable.x1, fast.x1), 1e-4);
  EXPECT_LT(rel(portable.x2, fast.x2), 1e-4);
  EXPECT_LT(rel(portable.x3, fast.x3), 1e-4);
  EXPECT_LT(rel(portable.x4, fast.x4), 1e-4);
  DkdOptions dkd;
  dkd.top_k = 256;
  for (int64_t b = 0; b < 2; ++b) {
    const auto [kf, sf] = net.detect(fast, b, dkd, region, {});
    const auto [kp, sp] = net.detect(Aliked::onCpu(portable, true), b, dkd, region, {});
    ASSERT_EQ(kf.size(0), 256);
    ASSERT_EQ(kp.size(0), 256);
    // The same NMS peaks; soft-argmax (temperature 0.1) moves them by less than 0.1 px.
    const auto nearest = std::get<0>(at::cdist(kp, kf, 2.0, /*no matmul: exact*/ 2).min(1));
    EXPECT_LT(nearest.max().item<float>(), 0.1f) << "image " << b;
    // Descriptors of the portable maps at the fast keypoints equal the fast ones.
    const auto df = net.describe(fast, b, kf, region), dp = net.describe(portable, b, kf, region);
    EXPECT_LT((df - dp).abs().max().item<float>(), 1e-3) << "image " << b;
  }
}

TEST_F(RealFrames, OutputIsDeterministicCappedAndInsideTheImage) {
  const auto& net = realModel("aliked-n16");
  AlikedRunOptions opt;
  opt.regions = {region};
  opt.dkd.top_k = 400;
  const auto a = net.forward(left, opt), b = net.forward(left, opt);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].keypoints.size(0), 400);
  EXPECT_TRUE(at::equal(a[0].keypoints, b[0].keypoints));
  EXPECT_TRUE(at::equal(a[0].descriptors, b[0].descriptors));
  EXPECT_EQ(a[0].descriptors.sizes().vec(), (std::vector<int64_t>{400, 128}));
  // Best first, scores in [0, 1], inside the image region, >= radius from its border.
  const auto s = a[0].scores;
  EXPECT_TRUE(at::equal(s, std::get<0>(at::sort(s, 0, true))));
  EXPECT_GE(s.min().item<float>(), 0.f);
  EXPECT_LE(s.max().item<float>(), 1.f);
  const auto x = a[0].keypoints.select(1, 0), y = a[0].keypoints.select(1, 1);
  EXPECT_GE(x.min().item<float>(), region.x0);
  EXPECT_LE(x.max().item<float>(), region.x0 + region.width - 1);
  EXPECT_GE(y.min().item<float>(), region.y0);
  EXPECT_LE(y.max().item<float>(), region.y0 + region.height - 1);
  // A smaller cap returns the strongest of the larger set; no descriptors when not asked.
  opt.dkd.top_k = 50;
  opt.descriptors = false;
  const auto c = net.forward(left, opt);
  // (the cap picks by the NMS-map score, the order is by the refined keypoint's score).
  ASSERT_EQ(c[0].keypoints.size(0), 50);
  EXPECT_LT(std::get<0>(pairwiseDistances(c[0].keypoints, a[0].keypoints).min(1)).max().item<float>(), 1e-4);
  EXPECT_FALSE(c[0].descriptors.defined());
  // Threshold mode: all keypoints above 0.2, at most n_limit of them.
  AlikedRunOptions th;
  th.regions = {region};
  th.dkd.n_limit = 120;
  const auto t = net.forward(left, th);
  EXPECT_EQ(t[0].keypoints.size(0), 120);
  // A batch of two gives each image's own result.
  AlikedRunOptions two = opt;
  two.regions = {region, region};
  const auto pair = net.forward(at::cat({right, left}), two);
  ASSERT_EQ(pair.size(), 2u);
  EXPECT_TRUE(at::allclose(pair[1].keypoints, c[0].keypoints, 1e-4, 1e-3));
}

/// Mutual nearest neighbours of two descriptor sets (rows): pairs (i, j).
std::vector<std::pair<int64_t, int64_t>> mutualNN(const torch::Tensor& d0, const torch::Tensor& d1) {
  const auto sim = at::mm(d0, d1.t());
  const auto nn01 = std::get<1>(sim.max(1)), nn10 = std::get<1>(sim.max(0));
  std::vector<std::pair<int64_t, int64_t>> m;
  const auto a = nn01.accessor<int64_t, 1>(), b = nn10.accessor<int64_t, 1>();
  for (int64_t i = 0; i < nn01.size(0); ++i)
    if (b[a[i]] == i) m.push_back({i, a[i]});
  return m;
}

/// Share of matches whose keypoints satisfy the calibrated stereo epipolar constraint: the
/// symmetric distance to the epipolar lines on the undistorted normalised plane, times the focal
/// length, below 2 px.
double epipolarInlierShare(const torch::Tensor& k0, const torch::Tensor& k1,
                           const std::vector<std::pair<int64_t, int64_t>>& m, const ImageRegion& region) {
  const auto stereo = testing::loadEurocStereo();
  const auto& cal0 = stereo.cam0;
  const auto& cal1 = stereo.cam1;
  const Eigen::Matrix3d& E = stereo.E;  // x0^T E x1 = 0
  const double f = 458.0;
  int inliers = 0;
  for (const auto& [i, j] : m) {
    const Eigen::Vector2d u0(k0[i][0].item<float>() - region.x0, k0[i][1].item<float>() - region.y0);
    const Eigen::Vector2d u1(k1[j][0].item<float>() - region.x0, k1[j][1].item<float>() - region.y0);
    Eigen::Vector3d b0, b1;
    if (!cal0.model->unproject(u0, b0) || !cal1.model->unproject(u1, b1)) continue;
    const Eigen::Vector3d x0 = b0 / b0.z(), x1 = b1 / b1.z();
    const Eigen::Vector3d l0 = E * x1, l1 = E.transpose() * x0;
    const double e = x0.dot(l0);
    const double d = 0.5 * (std::abs(e) / l0.head<2>().norm() + std::abs(e) / l1.head<2>().norm());
    if (d * f < 2.0) ++inliers;
  }
  return m.empty() ? 0.0 : static_cast<double>(inliers) / static_cast<double>(m.size());
}

TEST_F(RealFrames, StereoMatchesObeyEpipolarGeometryAndBeatRandomWeights) {
  AlikedRunOptions opt;
  opt.regions = {region, region};
  opt.dkd.top_k = 1000;
  const auto batch = at::cat({left, right});
  const auto real = realModel("aliked-n16").forward(batch, opt);
  const auto m = mutualNN(real[0].descriptors, real[1].descriptors);
  const double share = epipolarInlierShare(real[0].keypoints, real[1].keypoints, m, region);
  const Aliked random("aliked-n16", randomDict(alikedConfig("aliked-n16"), 7), "random");
  const auto rnd = random.forward(batch, opt);
  const auto mr = mutualNN(rnd[0].descriptors, rnd[1].descriptors);
  const double share_random = epipolarInlierShare(rnd[0].keypoints, rnd[1].keypoints, mr, region);
  std::printf(
      "n16 stereo: %zu mutual-NN matches, %.1f%% within 2 px of the epipolar line (random weights: %zu, %.1f%%)\n",
      m.size(), 100 * share, mr.size(), 100 * share_random);
  EXPECT_GT(m.size(), 300u);
  EXPECT_GT(share, 0.8);
  EXPECT_LT(share_random, 0.5 * share);
}

/// Share of keypoints of `a` with a keypoint of `b` within `tol` px.
double repeatability(const torch::Tensor& a, const torch::Tensor& b, double tol) {
  const auto d = pairwiseDistances(a, b);
  return (std::get<0>(d.min(1)) < tol).to(torch::kFloat32).mean().item<float>();
}

/// Share of cam0 keypoints with a cam1 point within 2 px of their epipolar line, at a disparity
/// of a point 0.5 m or more away.
double stereoRepeatability(const torch::Tensor& k0, const torch::Tensor& k1, const ImageRegion& region) {
  const auto stereo = testing::loadEurocStereo();
  const auto& cal0 = stereo.cam0;
  const auto& cal1 = stereo.cam1;
  const Eigen::Vector3d t = stereo.T_C0_C1.translation();
  const Eigen::Matrix3d& E = stereo.E;
  const auto normalised = [&](const camera::CameraModel& cam, const torch::Tensor& k) {
    std::vector<Eigen::Vector3d> out;
    for (int64_t i = 0; i < k.size(0); ++i) {
      Eigen::Vector3d b;
      const Eigen::Vector2d u(k[i][0].item<float>() - region.x0, k[i][1].item<float>() - region.y0);
      out.push_back(cam.unproject(u, b) ? Eigen::Vector3d(b / b.z()) : Eigen::Vector3d::Constant(1e9));
    }
    return out;
  };
  const auto x0 = normalised(*cal0.model, k0), x1 = normalised(*cal1.model, k1);
  const double f = 458.0, max_disparity = t.norm() / 0.5;
  int repeated = 0;
  for (const auto& a : x0) {
    const Eigen::Vector3d l = E.transpose() * a;  // line in cam1's normalised plane
    for (const auto& b : x1) {
      const double disparity = a.x() - b.x();
      if (std::abs(b.dot(l)) / l.head<2>().norm() * f < 2.0 && disparity > -0.01 && disparity < max_disparity) {
        ++repeated;
        break;
      }
    }
  }
  return static_cast<double>(repeated) / static_cast<double>(x0.size());
}

TEST_F(RealFrames, KeypointsRepeatOverTimeAndAcrossTheStereoPair) {
  const auto c0 = frames("cam0");
  // Frames 350, 351 of the clip: the camera rests, so the keypoints should survive sensor noise;
  // frame 100 (another view) is the control for chance coincidences.
  const auto a = toInput(io::readGrayImage(c0[350])).first, b = toInput(io::readGrayImage(c0[351])).first;
  AlikedRunOptions opt;
  opt.regions = {region, region, region, region};
  opt.dkd.top_k = 500;
  opt.descriptors = false;
  const auto r = realModel("aliked-t16").forward(at::cat({a, b, left, right}), opt);
  const double rep = repeatability(r[0].keypoints, r[1].keypoints, 2.0);
  const double control = repeatability(r[0].keypoints, r[2].keypoints, 2.0);
  // Stereo: against as many uniformly random points in cam1.
  const double stereo = stereoRepeatability(r[2].keypoints, r[3].keypoints, region);
  torch::manual_seed(5);
  const auto rnd = torch::rand({r[3].keypoints.size(0), 2}) * torch::tensor({751.f, 479.f}) +
                   torch::tensor({static_cast<float>(region.x0), static_cast<float>(region.y0)});
  const double stereo_chance = stereoRepeatability(r[2].keypoints, rnd, region);
  std::printf(
      "t16 repeatability within 2 px: resting camera %.2f (other view %.2f); stereo epipolar %.2f (random points "
      "%.2f)\n",
      rep, control, stereo, stereo_chance);
  EXPECT_GT(rep, 0.8);
  EXPECT_LT(control, 0.3);
  EXPECT_GT(stereo, 0.65);
  EXPECT_LT(stereo_chance, stereo - 0.3);
}

}  // namespace
}  // namespace dlvins::dnn
