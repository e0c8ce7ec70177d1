// SuperPoint v1: loading the official layout, the network's outputs, and the post-processing checked
// against its published definition (MagicLeap's demo_superpoint.py, LightGlue's superpoint.py).
// The official weights cannot be shipped, so the network tests use seeded random weights.

#include "dlvins/dnn/superpoint.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/io/image_io.h"
#include "support/test_paths.h"

namespace dlvins::dnn {
namespace {

// The published SuperPointNet layers (name, in, out, kernel).
const std::vector<std::tuple<std::string, int64_t, int64_t, int64_t>> kPublishedLayers = {
    {"conv1a", 1, 64, 3},    {"conv1b", 64, 64, 3},   {"conv2a", 64, 64, 3},   {"conv2b", 64, 64, 3},
    {"conv3a", 64, 128, 3},  {"conv3b", 128, 128, 3}, {"conv4a", 128, 128, 3}, {"conv4b", 128, 128, 3},
    {"convPa", 128, 256, 3}, {"convPb", 256, 65, 1},  {"convDa", 128, 256, 3}, {"convDb", 256, 256, 1}};

StateDict randomWeights(uint64_t seed) {
  torch::manual_seed(seed);
  StateDict d;
  for (const auto& [name, in, out, k] : kPublishedLayers) {
    d[name + ".weight"] = torch::randn({out, in, k, k}) * std::sqrt(2.0 / static_cast<double>(in * k * k));
    d[name + ".bias"] = torch::randn({out}) * 0.01;
  }
  return d;
}

// A checkpoint file in the official layout, written and read back through the checkpoint API.
std::filesystem::path writeCheckpoint(const StateDict& d, const std::string& tag) {
  const auto file = testing::makeTempDir(tag) / "superpoint_v1.pth";
  saveCheckpoint(d, file);
  return file;
}

SuperPoint loadNet(const std::string& tag, SuperPointOptions options = {}) {
  const auto file = writeCheckpoint(randomWeights(7), tag);
  return SuperPoint(loadCheckpoint(file), file, options);
}

// A smooth random-looking image in [0, 1] (seeded), [1, 1, h, w].
torch::Tensor testImage(int64_t h, int64_t w, uint64_t seed) {
  torch::manual_seed(seed);
  auto small = torch::rand({1, 1, h / 4 + 1, w / 4 + 1});
  return torch::upsample_bilinear2d(small, {h, w}, false).clamp(0, 1);
}

torch::Tensor l2n(const torch::Tensor& x) { return x / x.norm(2, 1, true); }

void expectValidFeatures(const SuperPointFeatures& f, int64_t h, int64_t w, int cap, bool descriptors) {
  const int64_t n = f.keypoints.size(0);
  ASSERT_EQ(f.keypoints.dim(), 2);
  ASSERT_EQ(f.keypoints.size(1), 2);
  ASSERT_EQ(f.scores.sizes(), (std::vector<int64_t>{n}));
  if (cap > 0) {
    EXPECT_LE(n, cap);
  }
  ASSERT_EQ(f.descriptors.size(0), n);
  ASSERT_EQ(f.descriptors.size(1), descriptors ? 256 : 0);
  auto kp = f.keypoints.accessor<float, 2>();
  auto sc = f.scores.accessor<float, 1>();
  for (int64_t i = 0; i < n; ++i) {
    EXPECT_GE(kp[i][0], 4);
    EXPECT_LE(kp[i][0], w - 5);
    EXPECT_GE(kp[i][1], 4);
    EXPECT_LE(kp[i][1], h - 5);
    EXPECT_GE(sc[i], 0.015f);
    EXPECT_LE(sc[i], 1.0f);
    if (i > 0) {
      EXPECT_GE(sc[i - 1], sc[i]);
    }
  }
  if (descriptors && n > 0) {
    const auto norms = f.descriptors.norm(2, 1);
    EXPECT_TRUE(torch::allclose(norms, torch::ones_like(norms), 1e-5, 1e-5));
  }
}

TEST(SuperPoint, LoadsOfficialLayoutWithPublishedParameterCount) {
  const StateDict d = randomWeights(1);
  int64_t total = 0;
  for (const auto& [k, v] : d) total += v.numel();
  EXPECT_EQ(total, 1300865);  // the table above matches the published architecture
  const auto file = writeCheckpoint(d, "sp_load");
  const SuperPoint net(loadCheckpoint(file), file);
  EXPECT_EQ(net.parameterCount(), 1300865);
  EXPECT_EQ(SuperPoint::kParameterCount, 1300865);
}

TEST(SuperPoint, MissingKeyIsAnInputErrorNamingIt) {
  StateDict d = randomWeights(1);
  d.erase("convDb.bias");
  const auto file = writeCheckpoint(d, "sp_missing");
  try {
    SuperPoint net(loadCheckpoint(file), file);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "convDb.bias");
    EXPECT_EQ(e.where().file, file.string());
  }
}

TEST(SuperPoint, WrongShapeIsAnInputErrorNamingIt) {
  StateDict d = randomWeights(1);
  d["conv3a.weight"] = torch::zeros({128, 64, 5, 5});
  const auto file = writeCheckpoint(d, "sp_shape");
  try {
    SuperPoint net(loadCheckpoint(file), file);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, "conv3a.weight");
    EXPECT_NE(std::string(e.what()).find("128, 64, 5, 5"), std::string::npos) << e.what();
  }
}

TEST(SuperPoint, RawOutputShapes) {
  SuperPoint net = loadNet("sp_raw");
  const auto raw = net.forwardRaw(torch::cat({testImage(96, 128, 1), testImage(96, 128, 2)}), true);
  EXPECT_EQ(raw.logits.sizes(), (std::vector<int64_t>{2, 65, 12, 16}));
  EXPECT_EQ(raw.descriptors.sizes(), (std::vector<int64_t>{2, 256, 12, 16}));
  EXPECT_FALSE(net.forwardRaw(testImage(96, 128, 1), false).descriptors.defined());
}

TEST(SuperPoint, NetworkMatchesPlainLibTorchLayers) {
  // The same layers written with plain torch ops (MagicLeap's forward): an independent check of the
  // layer order, ReLUs, pooling, and of the oneDNN paths (Winograd and direct).
  const StateDict d = randomWeights(3);
  const auto file = writeCheckpoint(d, "sp_ref");
  const torch::Tensor img = testImage(64, 80, 5);
  const auto c = [&](const torch::Tensor& x, const std::string& n) {
    const auto& w = d.at(n + ".weight");
    return torch::conv2d(x, w, d.at(n + ".bias"), 1, w.size(-1) / 2);
  };
  torch::NoGradGuard ng;
  auto x = c(img, "conv1a").relu();
  x = torch::max_pool2d(c(x, "conv1b").relu(), 2, 2);
  x = c(x, "conv2a").relu();
  x = torch::max_pool2d(c(x, "conv2b").relu(), 2, 2);
  x = c(x, "conv3a").relu();
  x = torch::max_pool2d(c(x, "conv3b").relu(), 2, 2);
  x = c(c(x, "conv4a").relu(), "conv4b").relu();
  const auto semi = c(c(x, "convPa").relu(), "convPb");
  const auto desc = c(c(x, "convDa").relu(), "convDb");
  for (const bool wino : {true, false}) {
    SuperPointOptions o;
    o.winograd = wino;
    SuperPoint net(loadCheckpoint(file), file, o);
    const auto raw = net.forwardRaw(img, true);
    std::cout << "winograd " << wino << ": conv1b " << net.implementation(1) << ", convPb " << net.implementation(9)
              << "\n";
    EXPECT_TRUE(torch::allclose(raw.logits, semi, 1e-4, 1e-4)) << (raw.logits - semi).abs().max().item<float>();
    EXPECT_TRUE(torch::allclose(raw.descriptors, desc, 1e-4, 1e-4))
        << (raw.descriptors - desc).abs().max().item<float>();
    if (!wino) {
      EXPECT_EQ(net.implementation(1).find("wino"), std::string::npos);
    }
  }
}

TEST(SuperPoint, WinogradKeepsDirectConvolutionsKeypointsOnARealFrame) {
  // EuRoC's 752x480: the Winograd kernels (where this CPU has them) change the heatmap by rounding
  // only, so the 256 keypoints stay those of direct convolution (a tie may swap).
  const auto dir = testing::sharedDir() / "data/euroc_MH_01_easy_clip/mav0/cam0/data";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "../shared not found: " << dir;
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  const auto im = io::readGrayImage(files.at(150));
  const torch::Tensor img =
      torch::from_blob(const_cast<uint8_t*>(im.pixels.data()), {1, 1, im.height, im.width}, torch::kUInt8)
          .to(torch::kFloat)
          .div(255.0);
  const auto file = writeCheckpoint(randomWeights(7), "sp_wino");
  SuperPointOptions direct_o;
  direct_o.winograd = false;
  SuperPoint wino(loadCheckpoint(file), file), direct(loadCheckpoint(file), file, direct_o);
  const auto a = wino.forward(img, 256, true)[0], b = direct.forward(img, 256, true)[0];
  std::cout << "conv1b: " << wino.implementation(1) << " / " << direct.implementation(1) << "\n";
  ASSERT_EQ(a.keypoints.size(0), 256);
  ASSERT_EQ(b.keypoints.size(0), 256);
  int same = 0;
  for (int64_t i = 0; i < 256; ++i)
    same += (b.keypoints - a.keypoints[i]).abs().sum(1).min().item<float>() == 0.0f ? 1 : 0;
  EXPECT_GE(same, 250) << same << " of 256 keypoints identical";
  const auto diff =
      (wino.forwardRaw(img, false).logits - direct.forwardRaw(img, false).logits).abs().max().item<float>();
  EXPECT_LT(diff, 1e-3) << "logit difference";
}

TEST(SuperPoint, ForwardShapesRangesAndDeterminism) {
  SuperPoint net = loadNet("sp_fwd");
  const torch::Tensor batch = torch::cat({testImage(120, 160, 1), testImage(120, 160, 2)});
  const auto a = net.forward(batch, 160);
  const auto b = net.forward(batch, 160);
  ASSERT_EQ(a.size(), 2u);
  for (std::size_t i = 0; i < a.size(); ++i) {
    expectValidFeatures(a[i], 120, 160, 160, true);
    EXPECT_GT(a[i].keypoints.size(0), 0);
    EXPECT_TRUE(torch::equal(a[i].keypoints, b[i].keypoints));
    EXPECT_TRUE(torch::equal(a[i].scores, b[i].scores));
    EXPECT_TRUE(torch::equal(a[i].descriptors, b[i].descriptors));
  }
  // A batch gives each image what it gets alone (up to kernel rounding: oneDNN may block B = 1 and B = 2
  // differently, so compare the network outputs rather than near-tie keypoint orders).
  const auto one = net.forwardRaw(testImage(120, 160, 2));
  const auto two = net.forwardRaw(batch);
  EXPECT_TRUE(torch::allclose(one.logits[0], two.logits[1], 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(one.descriptors[0], two.descriptors[1], 1e-4, 1e-4));
}

TEST(SuperPoint, CapsKeepTheBestOfTheUncappedResult) {
  SuperPoint net = loadNet("sp_cap");
  const torch::Tensor img = testImage(240, 320, 4);
  const auto all = net.forward(img, 0)[0];
  ASSERT_GT(all.keypoints.size(0), 384) << "random weights should give many keypoints";
  for (int cap : {160, 192, 256, 384}) {
    const auto f = net.forward(img, cap)[0];
    expectValidFeatures(f, 240, 320, cap, true);
    ASSERT_EQ(f.keypoints.size(0), cap);
    EXPECT_TRUE(torch::equal(f.keypoints, all.keypoints.narrow(0, 0, cap))) << cap;
    EXPECT_TRUE(torch::equal(f.scores, all.scores.narrow(0, 0, cap))) << cap;
    EXPECT_TRUE(torch::allclose(f.descriptors, all.descriptors.narrow(0, 0, cap), 1e-6, 1e-6)) << cap;
  }
}

TEST(SuperPoint, DescriptorsOffKeepsTheKeypoints) {
  SuperPoint net = loadNet("sp_nodesc");
  const torch::Tensor img = testImage(96, 128, 6);
  const auto with = net.forward(img, 256, true)[0];
  const auto without = net.forward(img, 256, false)[0];
  expectValidFeatures(without, 96, 128, 256, false);
  EXPECT_TRUE(torch::equal(with.keypoints, without.keypoints));
}

TEST(SuperPoint, OddImageSizeLetterboxedToMultipleOf8) {
  SuperPoint net = loadNet("sp_odd");
  const int64_t h = 61, w = 83;
  const torch::Tensor img = testImage(h, w, 8);
  EXPECT_THROW(net.forward(img, 100), InputError);
  // Letterbox: pad right/bottom with zeros to the next multiples of 8.
  const int64_t hp = (h + 7) / 8 * 8, wp = (w + 7) / 8 * 8;
  const torch::Tensor padded = torch::constant_pad_nd(img, {0, wp - w, 0, hp - h}, 0.0);
  ASSERT_EQ(padded.size(2), 64);
  ASSERT_EQ(padded.size(3), 88);
  const auto f = net.forward(padded, 100)[0];
  expectValidFeatures(f, hp, wp, 100, true);
}

TEST(SuperPoint, RejectsBadImages) {
  SuperPoint net = loadNet("sp_bad");
  EXPECT_THROW(net.forward(torch::rand({1, 3, 64, 64}), 10), InputError);
  EXPECT_THROW(net.forward(torch::rand({64, 64}), 10), InputError);
  EXPECT_THROW(net.forward(torch::zeros({1, 1, 64, 64}, torch::kUInt8), 10), InputError);
  EXPECT_THROW(net.forward(torch::rand({1, 1, 64, 64}), 10, true, {torch::ones({32, 32})}), InputError);
}

TEST(SuperPoint, MaskRestrictsKeypoints) {
  SuperPoint net = loadNet("sp_mask");
  const torch::Tensor img = testImage(96, 128, 9);
  torch::Tensor mask = torch::zeros({96, 128}, torch::kUInt8);
  mask.narrow(1, 64, 64).fill_(255);  // right half only
  const auto f = net.forward(img, 200, true, {mask})[0];
  ASSERT_GT(f.keypoints.size(0), 0);
  EXPECT_GE(f.keypoints.select(1, 0).min().item<float>(), 64.0f);
}

TEST(SuperPoint, Bfloat16PathAgreesWithFp32) {
  const auto file = writeCheckpoint(randomWeights(7), "sp_bf16");
  const StateDict d = loadCheckpoint(file);
  SuperPointOptions o;
  o.bfloat16 = true;
  SuperPoint fast(d, file, o);
  if (!fast.usesBfloat16()) GTEST_SKIP() << "no AVX-512 BF16 / oneDNN on this CPU";
  SuperPoint ref(d, file);
  EXPECT_FALSE(ref.usesBfloat16());
  const torch::Tensor img = testImage(120, 160, 12);
  const auto a = ref.forwardRaw(img), b = fast.forwardRaw(img);
  const double scale = a.logits.abs().max().item<double>();
  const double err = (a.logits - b.logits).abs().max().item<double>();
  std::cout << "bf16: max |logit error| " << err << " of max |logit| " << scale << "\n";
  EXPECT_LT(err, 0.05 * scale);
  EXPECT_GT(err, 0.0);  // it really ran in bfloat16
  // Per-cell descriptor directions agree.
  const auto cos = (l2n(a.descriptors) * l2n(b.descriptors)).sum(1);
  std::cout << "bf16: min descriptor cosine " << cos.min().item<double>() << "\n";
  EXPECT_GT(cos.min().item<double>(), 0.99);
}

// --- Post-processing against its published definition, without the network -----------------------

// Logits whose softmax puts (almost) all mass in one channel per cell; other cells go to the dustbin.
torch::Tensor peakLogits(int64_t hc, int64_t wc, const std::vector<std::tuple<int64_t, int64_t, int64_t>>& peaks) {
  torch::Tensor logits = torch::full({1, 65, hc, wc}, -10.0f);
  logits.select(1, 64).fill_(10.0f);  // dustbin everywhere
  for (const auto& [i, j, ch] : peaks) {
    logits[0][64][i][j] = -10.0f;
    logits[0][ch][i][j] = 10.0f;
  }
  return logits;
}

TEST(SuperPointPost, HeatmapIsSoftmaxWithDustbinDroppedAndDepthToSpace) {
  torch::manual_seed(11);
  const torch::Tensor logits = torch::randn({2, 65, 3, 5}) * 3;
  const torch::Tensor heat = superPointHeatmap(logits);
  ASSERT_EQ(heat.sizes(), (std::vector<int64_t>{2, 24, 40}));
  // MagicLeap's definition: exp / sum over 65 channels; channel c of cell (i, j) -> pixel (8i + c/8, 8j + c%8).
  auto l = logits.accessor<float, 4>();
  auto hm = heat.accessor<float, 3>();
  for (int64_t b = 0; b < 2; ++b)
    for (int64_t i = 0; i < 3; ++i)
      for (int64_t j = 0; j < 5; ++j) {
        double sum = 0;
        for (int64_t c = 0; c < 65; ++c) sum += std::exp(static_cast<double>(l[b][c][i][j]));
        for (int64_t c = 0; c < 64; ++c)
          ASSERT_NEAR(hm[b][8 * i + c / 8][8 * j + c % 8], std::exp(static_cast<double>(l[b][c][i][j])) / sum, 1e-6);
      }
}

TEST(SuperPointPost, PeaksPlacedByDepthToSpaceAreFound) {
  // Cells far apart (> NMS radius) with one dominant channel each; (row, col) = (8i + c/8, 8j + c%8).
  const std::vector<std::tuple<int64_t, int64_t, int64_t>> peaks = {
      {1, 1, 0}, {1, 3, 63}, {2, 2, 8 * 3 + 5}, {3, 4, 7}};
  const torch::Tensor heat = superPointHeatmap(peakLogits(5, 6, peaks))[0];
  const auto f = selectSuperPointKeypoints(heat, SuperPointOptions{}, 0);
  ASSERT_EQ(f.keypoints.size(0), 4);
  std::vector<std::pair<float, float>> got, want;
  for (int64_t k = 0; k < 4; ++k) got.emplace_back(f.keypoints[k][0].item<float>(), f.keypoints[k][1].item<float>());
  for (const auto& [i, j, c] : peaks)
    want.emplace_back(static_cast<float>(8 * j + c % 8), static_cast<float>(8 * i + c / 8));
  std::sort(got.begin(), got.end());
  std::sort(want.begin(), want.end());
  EXPECT_EQ(got, want);
  for (int64_t k = 0; k < 4; ++k) EXPECT_NEAR(f.scores[k].item<float>(), 1.0f, 1e-6f);
}

torch::Tensor heatWith(int64_t h, int64_t w, const std::vector<std::tuple<int64_t, int64_t, float>>& points) {
  torch::Tensor heat = torch::zeros({h, w});
  for (const auto& [x, y, s] : points) heat[y][x] = s;
  return heat;
}

std::vector<std::tuple<float, float, float>> asList(const SuperPointFeatures& f) {
  std::vector<std::tuple<float, float, float>> out;
  for (int64_t k = 0; k < f.keypoints.size(0); ++k)
    out.emplace_back(f.keypoints[k][0].item<float>(), f.keypoints[k][1].item<float>(), f.scores[k].item<float>());
  return out;
}

TEST(SuperPointPost, NmsKeepsTheLargerOfClosePeaksAndBothOfFarPeaks) {
  const SuperPointOptions o;  // radius 4 (infinity norm)
  // Closer than/at the radius (dx = 4, dy = 3): only the larger survives.
  EXPECT_EQ(asList(selectSuperPointKeypoints(heatWith(40, 40, {{10, 10, 0.5f}, {14, 13, 0.8f}}), o, 0)),
            (std::vector<std::tuple<float, float, float>>{{14, 13, 0.8f}}));
  // Farther than the radius (dx = 5): both survive, best first.
  EXPECT_EQ(asList(selectSuperPointKeypoints(heatWith(40, 40, {{10, 10, 0.5f}, {15, 10, 0.8f}}), o, 0)),
            (std::vector<std::tuple<float, float, float>>{{15, 10, 0.8f}, {10, 10, 0.5f}}));
  // Greedy chain (MagicLeap's nms_fast): A suppresses B, so C (close to B, far from A) survives.
  EXPECT_EQ(asList(selectSuperPointKeypoints(heatWith(40, 40, {{10, 10, 0.9f}, {13, 10, 0.8f}, {16, 10, 0.7f}}), o, 0)),
            (std::vector<std::tuple<float, float, float>>{{10, 10, 0.9f}, {16, 10, 0.7f}}));
}

TEST(SuperPointPost, ThresholdIsInclusive) {
  const SuperPointOptions o;  // 0.015
  EXPECT_EQ(asList(selectSuperPointKeypoints(heatWith(40, 40, {{10, 10, 0.015f}, {30, 30, 0.0149f}}), o, 0)),
            (std::vector<std::tuple<float, float, float>>{{10, 10, 0.015f}}));
}

TEST(SuperPointPost, BorderRemovalAfterNms) {
  const SuperPointOptions o;  // border 4: keep 4 <= x <= W-5
  const int64_t w = 40, h = 32;
  EXPECT_EQ(asList(selectSuperPointKeypoints(heatWith(h, w,
                                                      {{3, 16, 0.5f},
                                                       {4, 26, 0.5f},
                                                       {w - 5, 8, 0.4f},
                                                       {w - 4, 20, 0.9f},
                                                       {20, 3, 0.9f},
                                                       {20, h - 4, 0.9f},
                                                       {10, h - 5, 0.3f}}),
                                             o, 0)),
            (std::vector<std::tuple<float, float, float>>{{4, 26, 0.5f}, {w - 5, 8, 0.4f}, {10, h - 5, 0.3f}}));
  // A border point still suppresses its interior neighbour (both official codes remove borders after NMS).
  EXPECT_TRUE(asList(selectSuperPointKeypoints(heatWith(h, w, {{2, 16, 0.9f}, {5, 16, 0.5f}}), o, 0)).empty());
}

TEST(SuperPointPost, TopKAndMask) {
  const SuperPointOptions o;
  const torch::Tensor heat = heatWith(40, 40, {{5, 5, 0.2f}, {15, 5, 0.6f}, {25, 5, 0.4f}, {5, 25, 0.9f}});
  EXPECT_EQ(asList(selectSuperPointKeypoints(heat, o, 2)),
            (std::vector<std::tuple<float, float, float>>{{5, 25, 0.9f}, {15, 5, 0.6f}}));
  torch::Tensor mask = torch::ones({40, 40}, torch::kUInt8);
  mask[25][5] = 0;
  EXPECT_EQ(asList(selectSuperPointKeypoints(heat, o, 2, mask)),
            (std::vector<std::tuple<float, float, float>>{{15, 5, 0.6f}, {25, 5, 0.4f}}));
}

// LightGlue's published sampler, evaluated by hand: x' = (x - 3.5) / (8 Wc - 4.5) in [0, 1] maps onto cell
// centres 0 .. Wc-1 (align_corners), bilinear with zero padding, of per-cell normalised vectors.
std::vector<double> handSample(const torch::Tensor& coarse, double x, double y) {
  const int64_t c = coarse.size(0), hc = coarse.size(1), wc = coarse.size(2);
  const double u = (x - 3.5) / (8.0 * static_cast<double>(wc) - 4.5) * static_cast<double>(wc - 1);
  const double v = (y - 3.5) / (8.0 * static_cast<double>(hc) - 4.5) * static_cast<double>(hc - 1);
  const auto x0 = static_cast<int64_t>(std::floor(u)), y0 = static_cast<int64_t>(std::floor(v));
  std::vector<double> out(static_cast<std::size_t>(c), 0.0);
  auto a = coarse.accessor<float, 3>();
  for (int64_t dy = 0; dy <= 1; ++dy)
    for (int64_t dx = 0; dx <= 1; ++dx) {
      const int64_t xi = x0 + dx, yi = y0 + dy;
      if (xi < 0 || yi < 0 || xi >= wc || yi >= hc) continue;
      const double wgt = (dx ? u - static_cast<double>(x0) : 1 - (u - static_cast<double>(x0))) *
                         (dy ? v - static_cast<double>(y0) : 1 - (v - static_cast<double>(y0)));
      double n2 = 0;
      for (int64_t k = 0; k < c; ++k) n2 += static_cast<double>(a[k][yi][xi]) * a[k][yi][xi];
      for (int64_t k = 0; k < c; ++k) out[static_cast<std::size_t>(k)] += wgt * a[k][yi][xi] / std::sqrt(n2);
    }
  double n2 = 0;
  for (double e : out) n2 += e * e;
  for (double& e : out) e /= std::sqrt(n2);
  return out;
}

TEST(SuperPointPost, DescriptorSamplingFollowsThePublishedNormalisation) {
  torch::manual_seed(21);
  const int64_t hc = 3, wc = 4, c = 6;
  const torch::Tensor coarse = torch::randn({c, hc, wc}) * 5;
  // First cell centre (3.5, 3.5) and the last pixel (8 Wc - 1, 8 Hc - 1) land exactly on cells (0, 0) and
  // (Hc-1, Wc-1): there the descriptor is that cell's normalised vector.
  const torch::Tensor kp =
      torch::tensor({3.5f, 3.5f, 31.0f, 23.0f, 12.0f, 9.0f, 4.0f, 19.0f, 27.0f, 5.0f, 1.0f, 2.0f}).view({6, 2});
  const torch::Tensor d = sampleSuperPointDescriptors(coarse, kp);
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{6, c}));
  const auto cell00 = coarse.select(2, 0).select(1, 0);
  const auto cellLast = coarse.select(2, wc - 1).select(1, hc - 1);
  EXPECT_TRUE(torch::allclose(d[0], cell00 / cell00.norm(), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(d[1], cellLast / cellLast.norm(), 1e-5, 1e-5));
  for (int64_t k = 0; k < 6; ++k) {  // the last one is outside the cell centres: zero padding
    const auto want = handSample(coarse, kp[k][0].item<double>(), kp[k][1].item<double>());
    for (int64_t j = 0; j < c; ++j) EXPECT_NEAR(d[k][j].item<float>(), want[static_cast<std::size_t>(j)], 1e-5) << k;
  }
  EXPECT_EQ(sampleSuperPointDescriptors(coarse, torch::zeros({0, 2})).sizes(), (std::vector<int64_t>{0, c}));
}

}  // namespace
}  // namespace dlvins::dnn
