// XFeat and the shared machinery (pre-processing, adapter) against published definitions, real
// EuRoC frames with their calibration, and random-init weights as the control.
#include <algorithm>
#include <random>

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/cuda.h>
#include <opencv2/calib3d.hpp>

#include "dlvins/camera/camera_yaml.h"
#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/learned_extractor.h"
#include "dlvins/dnn/learned_extractors.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/dnn/preprocess.h"
#include "dlvins/dnn/vector_clones.h"
#include "dlvins/dnn/xfeat.h"
#include "dlvins/io/image_io.h"
#include "support/euroc_stereo.h"
#include "support/test_paths.h"

namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;
using dlvins::Image8U;
using dlvins::InputError;
using dlvins::dnn::InputGeometry;
using dlvins::dnn::LearnedExtractor;
using dlvins::dnn::XFeat;
using dlvins::frontend::ExtractorOptions;
using dlvins::frontend::Keypoints;

Image8U ramp(int w, int h) {
  Image8U im;
  im.width = w;
  im.height = h;
  im.pixels.resize(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      im.pixels[static_cast<size_t>(y) * w + x] = static_cast<uint8_t>((x * 7 + y * 13) % 256);
  return im;
}

dlvins::dnn::StateDict randomXFeatWeights(uint64_t seed) {
  torch::manual_seed(seed);
  dlvins::dnn::StateDict d;
  for (auto& [k, s] : XFeat::parameterShapes()) {
    if (k.find("running_mean") != std::string::npos)
      d[k] = torch::zeros(s);
    else if (k.find("running_var") != std::string::npos)
      d[k] = torch::ones(s);
    else if (s.size() == 4)
      d[k] = torch::randn(s) * std::sqrt(2.0 / static_cast<double>(s[1] * s[2] * s[3]));
    else
      d[k] = torch::zeros(s);
  }
  return d;
}

TEST(Preprocess, LetterboxPadsBottomRightWithZeros) {
  const Image8U im = ramp(750, 477);
  InputGeometry g;
  const auto x = dlvins::dnn::preprocess({&im, &im}, {1, 8, 32, dlvins::dnn::OfficialPreprocess::ResizeToGrid}, false,
                                         torch::kCPU, g);
  ASSERT_EQ(x.sizes(), (std::vector<int64_t>{2, 1, 480, 752}));
  EXPECT_EQ(g.net_width, 752);
  EXPECT_EQ(g.net_height, 480);
  EXPECT_FLOAT_EQ(x[1][0][476][749].item<float>(), im.at(749, 476) / 255.0f);
  EXPECT_FLOAT_EQ(x[0][0][10][20].item<float>(), im.at(20, 10) / 255.0f);
  EXPECT_EQ(x.narrow(2, 477, 3).abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(x.narrow(3, 750, 2).abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(g.toImage(3, 4), Eigen::Vector2d(3, 4));
  EXPECT_FALSE(g.inImage({750.0, 10.0}));
  EXPECT_TRUE(g.inImage({749.0, 476.0}));
}

TEST(Preprocess, ThreeChannelsReplicateGrey) {
  const Image8U im = ramp(64, 32);
  InputGeometry g;
  const auto x = dlvins::dnn::preprocess({&im}, {3, 32, 32, dlvins::dnn::OfficialPreprocess::ReplicatePadCentered},
                                         false, torch::kCPU, g);
  ASSERT_EQ(x.sizes(), (std::vector<int64_t>{1, 3, 32, 64}));
  EXPECT_TRUE(torch::equal(x[0][0], x[0][2]));
  EXPECT_TRUE(torch::equal(x[0][1], x[0][2]));
}

TEST(Preprocess, OfficialXFeatResizesTo736x480) {
  const Image8U im = ramp(752, 480);
  InputGeometry g;
  const auto x =
      dlvins::dnn::preprocess({&im}, XFeat(randomXFeatWeights(1), "x").preprocessing(), true, torch::kCPU, g);
  ASSERT_EQ(x.sizes(), (std::vector<int64_t>{1, 1, 480, 736}));
  EXPECT_DOUBLE_EQ(g.scale_x, 752.0 / 736.0);
  EXPECT_DOUBLE_EQ(g.scale_y, 1.0);
  // The last network column maps into the original image.
  EXPECT_TRUE(g.inImage(g.toImage(735, 479)));
  EXPECT_NEAR(g.toImage(735, 0).x(), 735 * 752.0 / 736.0, 1e-9);
}

TEST(Preprocess, OfficialAlikedReplicatesEdgesSplitEvenly) {
  const Image8U im = ramp(750, 470);  // -> 768 x 480: 18 columns (9 + 9), 10 rows (5 + 5)
  InputGeometry g;
  const auto x = dlvins::dnn::preprocess({&im}, {3, 32, 32, dlvins::dnn::OfficialPreprocess::ReplicatePadCentered},
                                         true, torch::kCPU, g);
  ASSERT_EQ(x.sizes(), (std::vector<int64_t>{1, 3, 480, 768}));
  EXPECT_EQ(g.offset_x, -9);
  EXPECT_EQ(g.offset_y, -5);
  EXPECT_FLOAT_EQ(x[0][0][0][0].item<float>(), im.at(0, 0) / 255.0f);          // corner replicated
  EXPECT_FLOAT_EQ(x[0][0][5 + 3][9 + 4].item<float>(), im.at(4, 3) / 255.0f);  // content shifted
  EXPECT_FLOAT_EQ(x[0][0][479][767].item<float>(), im.at(749, 469) / 255.0f);
  EXPECT_EQ(g.toImage(9 + 4, 5 + 3), Eigen::Vector2d(4, 3));
}

TEST(Preprocess, DeviceAndBadInput) {
  if (!torch::cuda::is_available()) {
    EXPECT_THROW(dlvins::dnn::selectDevice("cuda"), InputError);
  }
  EXPECT_THROW(dlvins::dnn::selectDevice("tpu"), InputError);
  EXPECT_THROW(dlvins::dnn::isOfficialPreprocess("stretch"), InputError);
  EXPECT_THROW(dlvins::dnn::checkThreads(-1, "extractor.threads"), InputError);
  {
    // Thread counts are scoped: an extractor and a matcher on one thread keep their own.
    const int before = at::get_num_threads();
    const int other = before == 1 ? 2 : 1;
    {
      const dlvins::dnn::ScopedThreads scoped(other);
      EXPECT_EQ(at::get_num_threads(), other);
    }
    EXPECT_EQ(at::get_num_threads(), before);
  }
  Image8U empty;
  InputGeometry g;
  EXPECT_THROW(dlvins::dnn::preprocess({&empty}, {}, false, torch::kCPU, g), InputError);
  const Image8U a = ramp(64, 32), b = ramp(32, 32);
  EXPECT_THROW(dlvins::dnn::preprocess({&a, &b}, {}, false, torch::kCPU, g), InputError);
}

// The official _unfold2d(x, 8) by its definition: channel 8r+s of cell (i, j) is pixel (8i+r, 8j+s).
TEST(XFeatOps, UnfoldMatchesItsDefinition) {
  const int64_t h = 16, w = 24;
  const auto x = torch::arange(h * w, torch::kFloat32).view({1, 1, h, w});
  const auto u = XFeat::unfold8(x);
  ASSERT_EQ(u.sizes(), (std::vector<int64_t>{1, 64, 2, 3}));
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      for (int r = 0; r < 8; ++r)
        for (int s = 0; s < 8; ++s)
          ASSERT_EQ(u[0][8 * r + s][i][j].item<float>(), x[0][0][8 * i + r][8 * j + s].item<float>());
}

// get_kpts_heatmap: softmax over 65, dustbin dropped, channel c of cell (i, j) -> pixel (8i + c/8, 8j + c%8).
TEST(XFeatOps, HeatmapPutsEachCellChannelAtItsPixel) {
  auto logits = torch::zeros({1, 65, 2, 3});
  logits[0][64][0][0] = 30.0f;  // dustbin wins in cell (0, 0)
  logits[0][8 * 3 + 5][0][1] = 30.0f;
  logits[0][8 * 7 + 0][1][2] = 30.0f;
  const auto heat = XFeat::keypointHeatmap(logits);
  ASSERT_EQ(heat.sizes(), (std::vector<int64_t>{1, 1, 16, 24}));
  EXPECT_LT(heat[0][0].narrow(0, 0, 8).narrow(1, 0, 8).max().item<float>(), 1e-9f);
  EXPECT_NEAR(heat[0][0][3][8 + 5].item<float>(), 1.0f, 1e-6f);
  EXPECT_NEAR(heat[0][0][8 + 7][16].item<float>(), 1.0f, 1e-6f);
  // Uniform logits: every pixel 1/65.
  const auto flat = XFeat::keypointHeatmap(torch::zeros({1, 65, 1, 1}));
  EXPECT_NEAR(flat.max().item<float>(), 1.0f / 65, 1e-7f);
  EXPECT_NEAR(flat.min().item<float>(), 1.0f / 65, 1e-7f);
}

TEST(XFeatWeights, MissingOrMisshapenTensorNamesKey) {
  auto d = randomXFeatWeights(1);
  d.erase("block3.1.layer.0.weight");
  try {
    XFeat x(d, "weights.pt");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("weights.pt"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("block3.1.layer.0.weight"));
  }
  d = randomXFeatWeights(1);
  d["keypoint_head.3.weight"] = torch::zeros({64, 64, 1, 1});
  EXPECT_THROW(XFeat(d, "weights.pt"), InputError);
}

// Official (un-fused) layout: conv + BatchNorm running statistics + num_batches_tracked +
// fine_matcher.* must load and give the same network as the BN-fused form of the same weights.
TEST(XFeatWeights, UnfusedLayoutEqualsFusedForm) {
  auto d = randomXFeatWeights(2);
  torch::manual_seed(3);
  for (auto& [k, v] : d) {
    if (k.find("running_mean") != std::string::npos) v = torch::randn(v.sizes()) * 0.1;
    if (k.find("running_var") != std::string::npos) v = torch::rand(v.sizes()) + 0.5;
  }
  auto official = d;
  for (auto& [k, s] : XFeat::parameterShapes())
    if (k.find("running_mean") != std::string::npos)
      official[k.substr(0, k.size() - 12) + "num_batches_tracked"] = torch::tensor(int64_t{1000});
  official["fine_matcher.0.weight"] = torch::zeros({512, 128});
  const auto dir = t::makeTempDir("xfeat_unfused");
  dlvins::dnn::saveCheckpoint(official, dir / "xfeat.pt");
  XFeat a(dlvins::dnn::loadCheckpoint(dir / "xfeat.pt"), dir / "xfeat.pt");
  // Fused by hand: w' = w / sqrt(var + eps); running_mean' = mean / sqrt(var+eps) * sqrt(1 - eps') ...
  // simpler: identity-plus-shift BN (var = 1 - 1e-5 -> scale 1) holding the folded shift.
  auto fused = d;
  for (auto& [k, s] : XFeat::parameterShapes()) {
    if (k.find("running_var") == std::string::npos) continue;
    const std::string p = k.substr(0, k.size() - std::string("1.running_var").size());
    const auto inv = (d.at(k) + 1e-5).rsqrt();
    fused[p + "0.weight"] = d.at(p + "0.weight") * inv.view({-1, 1, 1, 1});
    fused[p + "1.running_mean"] = d.at(p + "1.running_mean") * inv;
    fused[p + "1.running_var"] = torch::full(s, 1.0 - 1e-5);
  }
  XFeat b(fused, "fused");
  const Image8U im = ramp(64, 48);
  InputGeometry g;
  const auto x = dlvins::dnn::preprocess({&im}, a.preprocessing(), false, torch::kCPU, g);
  const auto oa = a.forward(x), ob = b.forward(x);
  EXPECT_TRUE(torch::allclose(oa.feats, ob.feats, 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(oa.logits, ob.logits, 1e-4, 1e-5));
}

// ---- real weights, real frames ----

fs::path eurocDir() { return t::eurocClipMav0(); }

std::vector<fs::path> frames(const std::string& cam) {
  std::vector<fs::path> f;
  for (const auto& e : fs::directory_iterator(eurocDir() / cam / "data")) f.push_back(e.path());
  std::sort(f.begin(), f.end());
  return f;
}

std::unique_ptr<LearnedExtractor> makeXFeat(const std::string& preprocess = "letterbox", bool random = false) {
  ExtractorOptions o;
  o.preprocess = preprocess;
  const fs::path file = t::sharedDir() / "models/xfeat/xfeat_bnfused_from_onnx.pt";
  auto net = random ? std::make_unique<XFeat>(randomXFeatWeights(7), "random") : XFeat::fromFile(file);
  return std::make_unique<LearnedExtractor>(std::move(net), o, 0, 0);
}

/// Mutual nearest neighbours by descriptor dot product.
std::vector<std::pair<int, int>> mutualNN(const Keypoints& a, const Keypoints& b) {
  const Eigen::MatrixXf s = a.descriptors * b.descriptors.transpose();
  std::vector<std::pair<int, int>> m;
  for (Eigen::Index i = 0; i < s.rows(); ++i) {
    Eigen::Index j, i2;
    s.row(i).maxCoeff(&j);
    s.col(j).maxCoeff(&i2);
    if (i2 == i) m.emplace_back(static_cast<int>(i), static_cast<int>(j));
  }
  return m;
}

/// Fraction of matches within `px` of their epipolar line in cam1 (pixels at cam1's fx), from
/// the EuRoC calibration (sensor.yaml T_BS and intrinsics, distortion undone by unproject).
double epipolarInliers(const Keypoints& k0, const Keypoints& k1, const std::vector<std::pair<int, int>>& m, double px) {
  const auto stereo = t::loadEurocStereo();
  const auto& c0 = stereo.cam0;
  const auto& c1 = stereo.cam1;
  const Eigen::Matrix3d E = stereo.E.transpose();  // x1^T E x0 = 0
  const double fx = c1.model->parameters()[0];
  int good = 0;
  for (const auto& [i, j] : m) {
    Eigen::Vector3d b0, b1;
    if (!c0.model->unproject(k0.px[static_cast<size_t>(i)], b0) ||
        !c1.model->unproject(k1.px[static_cast<size_t>(j)], b1))
      continue;
    const Eigen::Vector3d l = E * (b0 / b0.z());
    const double d = std::abs((b1 / b1.z()).dot(l)) / l.head<2>().norm();
    if (d * fx < px) ++good;
  }
  return m.empty() ? 0.0 : static_cast<double>(good) / static_cast<double>(m.size());
}

/// Fraction of keypoints of `a` with a keypoint of `b` within `px`.
double repeatability(const Keypoints& a, const Keypoints& b, double px) {
  int n = 0;
  for (const auto& p : a.px)
    for (const auto& q : b.px)
      if ((p - q).norm() < px) {
        ++n;
        break;
      }
  return a.size() ? static_cast<double>(n) / static_cast<double>(a.size()) : 0.0;
}

// The fused heatmap + NMS loop equals the official tensor formulation (softmax, pixel shuffle,
// MaxPool2d(5, 1, 2), x == max & x > 0.05, nonzero) on a real frame: the heat to float rounding
// (our exp against ATen's), the peaks of that heat exactly.
TEST(XFeatReal, FusedSelectionEqualsTensorFormulation) {
  DLVINS_REQUIRE_SHARED();
  auto net = XFeat::fromFile(t::sharedDir() / "models/xfeat/xfeat_bnfused_from_onnx.pt");
  const Image8U im = dlvins::io::readGrayImage(frames("cam0")[50]);
  InputGeometry g;
  c10::InferenceMode guard;
  const auto x = dlvins::dnn::preprocess({&im}, net->preprocessing(), false, torch::kCPU, g);
  const auto o = net->forward(x);
  const auto heat = XFeat::keypointHeatmap(o.logits.contiguous());
  std::vector<int64_t> yx;
  for (const int lanes : {8, 4}) {  // the narrower vector widths give the same heat
    const int used = dlvins::dnn::setVectorLanes(lanes);
    net->selectCandidates(o.logits[0], 480, 752, yx);
    const auto narrow = torch::from_blob(const_cast<float*>(net->heat().data()), {1, 1, 480, 752}, torch::kFloat32);
    EXPECT_LT((narrow - heat).abs().max().item<float>(), 1e-6f) << used << " lanes";
  }
  dlvins::dnn::setVectorLanes(0);
  net->selectCandidates(o.logits[0], 480, 752, yx);
  const auto mine = torch::from_blob(const_cast<float*>(net->heat().data()), {1, 1, 480, 752}, torch::kFloat32);
  EXPECT_LT((mine - heat).abs().max().item<float>(), 1e-6f);
  const auto peaks = torch::nonzero((mine == torch::max_pool2d(mine, 5, 1, 2)).logical_and(mine > 0.05f)[0][0]);
  ASSERT_EQ(static_cast<int64_t>(yx.size()), peaks.numel());
  EXPECT_GT(peaks.size(0), 1000);
  const auto ours = torch::from_blob(yx.data(), {peaks.size(0), 2}, torch::kInt64);
  EXPECT_TRUE(torch::equal(ours, peaks));
  // ATen's heat gives nearly the same peaks (a near-tie may flip).
  const auto official = torch::nonzero((heat == torch::max_pool2d(heat, 5, 1, 2)).logical_and(heat > 0.05f)[0][0]);
  EXPECT_LT(std::abs(official.size(0) - peaks.size(0)), 5);
}

// The oneDNN graph (fused activations, the skip and pyramid sums, the 8x8 stride-8 form of the
// unfold + 1x1 keypoint layer) against XFeatModel's layers in LibTorch, on a real stereo batch.
TEST(XFeatReal, OneDnnGraphEqualsLibTorchLayers) {
  DLVINS_REQUIRE_SHARED();
  auto net = XFeat::fromFile(t::sharedDir() / "models/xfeat/xfeat_bnfused_from_onnx.pt");
  if (net->implementation() != "onednn") GTEST_SKIP() << "built without oneDNN (libdnnl-dev)";
  const Image8U a = dlvins::io::readGrayImage(frames("cam0")[120]);
  const Image8U b = dlvins::io::readGrayImage(frames("cam1")[120]);
  InputGeometry g;
  c10::InferenceMode guard;
  const auto x = dlvins::dnn::preprocess({&a, &b}, net->preprocessing(), false, torch::kCPU, g);
  const auto fast = net->forward(x);
  net->setOneDnn(false);
  const auto ref = net->forward(x);
  const auto rel = [](const torch::Tensor& p, const torch::Tensor& q) {
    return (p - q).abs().max().item<double>() / q.abs().max().item<double>();
  };
  ASSERT_EQ(fast.feats.sizes(), ref.feats.sizes());
  ASSERT_EQ(fast.logits.sizes(), ref.logits.sizes());
  ASSERT_EQ(fast.heatmap.sizes(), ref.heatmap.sizes());
  EXPECT_LT(rel(fast.feats, ref.feats), 1e-4);
  EXPECT_LT(rel(fast.logits, ref.logits), 1e-4);
  EXPECT_LT(rel(fast.heatmap, ref.heatmap), 1e-4);
  // The same strongest 256 keypoints on both paths, up to near-ties in the score order.
  net->setOneDnn(true);
  const auto kf = net->detect(x, false);
  net->setOneDnn(false);
  const auto kr = net->detect(x, false);
  for (std::size_t i = 0; i < 2; ++i) {
    ASSERT_GT(kr[i].keypoints.size(0), 256);
    ASSERT_GT(kf[i].keypoints.size(0), 256);
    const auto top_f = kf[i].keypoints.narrow(0, 0, 256), top_r = kr[i].keypoints.narrow(0, 0, 256);
    const auto same = (top_f.unsqueeze(1) - top_r.unsqueeze(0)).abs().sum(2).eq(0).any(1).sum().item<int64_t>();
    EXPECT_GE(same, 250) << "image " << i;
  }
}

TEST(XFeatReal, DeterministicCappedScoredAndNormalised) {
  DLVINS_REQUIRE_SHARED();
  auto x = makeXFeat();
  const Image8U im = dlvins::io::readGrayImage(frames("cam0")[100]);
  const Keypoints a = x->extract(im, 384, nullptr), b = x->extract(im, 384, nullptr);
  ASSERT_EQ(a.size(), 384u);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a.px[i], b.px[i]);
  EXPECT_EQ(a.descriptors, b.descriptors);
  ASSERT_EQ(a.descriptors.cols(), 64);
  for (Eigen::Index i = 0; i < a.descriptors.rows(); ++i) EXPECT_NEAR(a.descriptors.row(i).norm(), 1.0f, 1e-5f);
  for (size_t i = 0; i + 1 < a.size(); ++i) EXPECT_GE(a.scores[i], a.scores[i + 1]);
  for (float s : a.scores) EXPECT_TRUE(s > 0.0f && s <= 1.0f);
  for (int cap : {160, 192, 256}) {
    const Keypoints c = x->extract(im, cap, nullptr);
    ASSERT_EQ(c.size(), static_cast<size_t>(cap));
    for (size_t i = 0; i < c.size(); ++i) EXPECT_EQ(c.px[i], a.px[i]) << "the cap keeps the best";
  }
}

TEST(XFeatReal, MaskHonouredAndDescriptorsOff) {
  DLVINS_REQUIRE_SHARED();
  auto x = makeXFeat();
  const Image8U im = dlvins::io::readGrayImage(frames("cam0")[100]);
  Image8U mask = im;
  for (int y = 0; y < im.height; ++y)
    for (int xx = 0; xx < im.width; ++xx) mask.pixels[static_cast<size_t>(y) * im.width + xx] = xx < 376 ? 255 : 0;
  const Keypoints k = x->extract(im, 200, &mask);
  ASSERT_EQ(k.size(), 200u);
  for (const auto& p : k.px) EXPECT_LT(std::lround(p.x()), 376);
  ExtractorOptions o;
  o.descriptors = false;
  LearnedExtractor nodesc(XFeat::fromFile(t::sharedDir() / "models/xfeat/xfeat_bnfused_from_onnx.pt"), o, 0, 0);
  const Keypoints n = nodesc.extract(im, 200, &mask);
  EXPECT_EQ(n.descriptors.size(), 0);
  ASSERT_EQ(n.size(), k.size());
  for (size_t i = 0; i < n.size(); ++i) EXPECT_EQ(n.px[i], k.px[i]);
}

TEST(XFeatReal, StereoMatchesAreEpipolarConsistentUnlikeRandomWeights) {
  DLVINS_REQUIRE_SHARED();
  const Image8U l = dlvins::io::readGrayImage(frames("cam0")[200]);
  const Image8U r = dlvins::io::readGrayImage(frames("cam1")[200]);
  auto trained = makeXFeat();
  auto random = makeXFeat("letterbox", true);
  const auto kt = trained->extractBatch({&l, &r}, 512, {});
  const auto kr = random->extractBatch({&l, &r}, 512, {});
  // The batch of two equals two single calls.
  const Keypoints single = trained->extract(r, 512, nullptr);
  ASSERT_EQ(single.size(), kt[1].size());
  for (size_t i = 0; i < single.size(); ++i) EXPECT_LT((single.px[i] - kt[1].px[i]).norm(), 1e-9);
  const auto mt = mutualNN(kt[0], kt[1]), mr = mutualNN(kr[0], kr[1]);
  const double it = epipolarInliers(kt[0], kt[1], mt, 2.0), ir = epipolarInliers(kr[0], kr[1], mr, 2.0);
  std::printf("mutual-NN matches: trained %zu (%.1f%% within 2 px of the epipolar line), random %zu (%.1f%%)\n",
              mt.size(), 100 * it, mr.size(), 100 * ir);
  EXPECT_GT(mt.size(), 150u);
  EXPECT_GT(it, 0.7);
  EXPECT_LT(ir, it / 2);
  // Keypoints repeat across the pair: most cam0 keypoints with an epipolar-consistent match.
  EXPECT_GT(it * static_cast<double>(mt.size()) / static_cast<double>(kt[0].size()), 0.3);
}

/// Mutual-NN matches that are inliers of a RANSAC fundamental matrix (1 px).
int fundamentalInliers(const Keypoints& a, const Keypoints& b) {
  const auto m = mutualNN(a, b);
  std::vector<cv::Point2f> pa, pb;
  for (const auto& [i, j] : m) {
    pa.emplace_back(static_cast<float>(a.px[static_cast<size_t>(i)].x()),
                    static_cast<float>(a.px[static_cast<size_t>(i)].y()));
    pb.emplace_back(static_cast<float>(b.px[static_cast<size_t>(j)].x()),
                    static_cast<float>(b.px[static_cast<size_t>(j)].y()));
  }
  if (pa.size() < 8) return 0;
  cv::setRNGSeed(1);
  std::vector<uchar> inlier;
  cv::findFundamentalMat(pa, pb, cv::FM_RANSAC, 1.0, 0.999, inlier);
  return static_cast<int>(std::count(inlier.begin(), inlier.end(), 1));
}

// Consecutive frames move a lot in this clip (mean absolute grey difference ~30), so keypoints are
// compared through their matches: they must be explained by one epipolar geometry.
TEST(XFeatReal, KeypointsRepeatOnConsecutiveFrames) {
  DLVINS_REQUIRE_SHARED();
  auto trained = makeXFeat();
  auto random = makeXFeat("letterbox", true);
  const auto f = frames("cam0");
  for (int gap : {1, 4}) {
    const Image8U a = dlvins::io::readGrayImage(f[300]),
                  b = dlvins::io::readGrayImage(f[300 + static_cast<size_t>(gap)]);
    const int it = fundamentalInliers(trained->extract(a, 512, nullptr), trained->extract(b, 512, nullptr));
    const int ir = fundamentalInliers(random->extract(a, 512, nullptr), random->extract(b, 512, nullptr));
    std::printf("frames 300->%d, 512 keypoints: RANSAC-F inlier matches trained %d, random %d\n", 300 + gap, it, ir);
    EXPECT_GT(it, 512 * 0.3) << "a third of the keypoints re-found consistently, gap " << gap;
    if (gap > 1) {
      // Random conv features still match tiny motions; with more motion the trained net must lead.
      EXPECT_GT(it, 3 * ir / 2) << "trained weights clearly ahead of random ones";
    }
  }
}

TEST(XFeatReal, OfficialPreprocessingMapsBackInto752x480) {
  DLVINS_REQUIRE_SHARED();
  auto official = makeXFeat("official");
  auto letterbox = makeXFeat("letterbox");
  const Image8U im = dlvins::io::readGrayImage(frames("cam0")[200]);
  const Keypoints o = official->extract(im, 384, nullptr);
  ASSERT_EQ(o.size(), 384u);
  for (const auto& p : o.px) {
    // The official code multiplies integer positions in the 736 x 480 input by 752 / 736.
    const double k = p.x() * 736.0 / 752.0;
    EXPECT_NEAR(k, std::round(k), 1e-9);
    EXPECT_EQ(p.y(), std::round(p.y()));
    EXPECT_GE(p.x(), 0.0);
    EXPECT_LE(p.x(), 751.0);
    EXPECT_LE(p.y(), 479.0);
  }
  // Both see the same scene: most official keypoints have a letterbox keypoint within 3 px.
  EXPECT_GT(repeatability(o, letterbox->extract(im, 384, nullptr), 3.0), 0.5);
}

// A 517 x 333 crop (padded to 520 x 336) at an offset of whole 8 px cells: the keypoints are the
// full image's, shifted (the keypoint head works on 8 x 8 cells, so the offset keeps the cells).
TEST(XFeatReal, LetterboxHandlesOddSizes) {
  DLVINS_REQUIRE_SHARED();
  auto x = makeXFeat();
  const Image8U full = dlvins::io::readGrayImage(frames("cam0")[200]);
  Image8U crop;
  crop.width = 517;
  crop.height = 333;
  for (int y = 0; y < crop.height; ++y)
    for (int xx = 0; xx < crop.width; ++xx) crop.pixels.push_back(full.at(xx + 16, y + 8));
  const Keypoints k = x->extract(crop, 256, nullptr);
  ASSERT_EQ(k.size(), 256u);
  for (const auto& p : k.px) {
    EXPECT_LT(p.x(), 516.5);
    EXPECT_LT(p.y(), 332.5);
  }
  Keypoints shifted = k;
  for (auto& p : shifted.px) p += Eigen::Vector2d(16, 8);
  EXPECT_GT(repeatability(shifted, x->extract(full, 100000, nullptr), 1.0), 0.8);
}

TEST(XFeatRegistry, RegisteredAndFindsModelOrNamesUrl) {
  dlvins::dnn::registerLearnedExtractors();
  const auto names = dlvins::frontend::extractorNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "xfeat"), names.end());
  ExtractorOptions o;
  o.models_dir = (t::makeTempDir("nomodels")).string();
  // With ../shared present the fallback roots find it; check the error message on a model that is absent.
  try {
    dlvins::dnn::requireModelFile(dlvins::dnn::modelInfo("raco"), o.models_dir);
    GTEST_SKIP() << "raco present";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("github.com/cvg/RaCo"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr(o.models_dir));
  }
  o.device = "cuda";
  if (!torch::cuda::is_available() && !t::sharedDir().empty()) {
    EXPECT_THROW(dlvins::frontend::makeExtractor("xfeat", o), InputError);
  }
}

TEST(ModelCatalog, SharedModelsVerify) {
  DLVINS_REQUIRE_SHARED();
  const std::string dir = (t::sharedDir() / "models").string();
  for (const char* name : {"aliked-t16", "aliked-n16", "aliked-n16rot", "aliked-n32", "xfeat"}) {
    const auto c = dlvins::dnn::verifyModel(dlvins::dnn::modelInfo(name), dir);
    EXPECT_TRUE(c.ok) << name << ": " << (c.problems.empty() ? "" : c.problems.front());
    EXPECT_EQ(c.sha256_status, "match") << name;
  }
}

}  // namespace
