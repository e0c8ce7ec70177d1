// The oneDNN convolution graph (Winograd and direct kernels, fused ReLU, 2x2 max-pool, branches)
// against the same layers written with plain LibTorch ops.

#include "dlvins/dnn/onednn_convnet.h"

#include <cmath>
#include <iostream>
#include <vector>

#include <gtest/gtest.h>
#include <torch/nn/functional.h>
#include <torch/torch.h>

#include "dlvins/core/error.h"

namespace dlvins::dnn {
namespace {

ConvNetLayer layer(int64_t in, int64_t out, int64_t k, int input, bool relu, bool pool, bool wino) {
  ConvNetLayer l;
  l.weight = torch::randn({out, in, k, k}) * std::sqrt(2.0 / static_cast<double>(in * k * k));
  l.bias = torch::randn({out}) * 0.1;
  l.input = input;
  l.relu = relu;
  l.pool2 = pool;
  l.winograd = wino;
  return l;
}

// A SuperPoint-like graph: a stem, a pooled trunk and two heads reading the trunk's last layer.
std::vector<ConvNetLayer> graph(bool wino) {
  torch::manual_seed(11);
  return {layer(1, 16, 3, -1, true, false, false), layer(16, 64, 3, 0, true, true, wino),
          layer(64, 64, 3, 1, true, false, wino),  layer(64, 32, 1, 2, false, false, false),
          layer(64, 48, 3, 2, true, false, wino),  layer(48, 8, 1, 4, false, false, false)};
}

torch::Tensor reference(const std::vector<ConvNetLayer>& g, const torch::Tensor& x, int out) {
  namespace F = torch::nn::functional;
  std::vector<torch::Tensor> y(g.size());
  for (std::size_t i = 0; i <= static_cast<std::size_t>(out); ++i) {
    const auto& l = g[i];
    auto in = l.input < 0 ? x : y[static_cast<std::size_t>(l.input)];
    if (!in.defined()) continue;
    torch::Tensor v;
    if (l.op == ConvNetLayer::Op::Resize) {
      const auto& ref = y[static_cast<std::size_t>(l.size_of)];
      v = F::interpolate(in, F::InterpolateFuncOptions()
                                 .size(std::vector<int64_t>{ref.size(2), ref.size(3)})
                                 .mode(torch::kBilinear)
                                 .align_corners(false));
    } else {
      if (l.input_avg_pool > 1) in = torch::avg_pool2d(in, l.input_avg_pool, l.input_avg_pool);
      v = torch::conv2d(in, l.weight, l.bias, l.stride, l.padding >= 0 ? l.padding : l.weight.size(2) / 2);
    }
    if (l.relu) v = v.relu();
    if (l.sigmoid) v = v.sigmoid();
    if (l.add >= 0) v = v + y[static_cast<std::size_t>(l.add)];
    if (l.pool2) v = torch::max_pool2d(v, 2, 2);
    y[i] = v;
  }
  return y[static_cast<std::size_t>(out)];
}

// An XFeat-like graph: stride-2 convs, a skip branch from the average-pooled image added in,
// pyramid levels resized bilinearly and summed, a sigmoid head and an 8x8 stride-8 conv of the image.
std::vector<ConvNetLayer> pyramidGraph() {
  torch::manual_seed(12);
  auto conv = [](int64_t in, int64_t out, int64_t k, int input, int stride) {
    ConvNetLayer l = layer(in, out, k, input, true, false, false);
    l.stride = stride;
    return l;
  };
  std::vector<ConvNetLayer> g;
  g.push_back(conv(1, 8, 3, -1, 2));  // 0: H/2
  g.push_back(conv(8, 24, 3, 0, 2));  // 1: H/4
  auto skip = conv(1, 24, 1, -1, 1);  // 2: conv(avgpool4(image)) + layer 1
  skip.relu = false;
  skip.input_avg_pool = 4;
  skip.add = 1;
  g.push_back(skip);
  g.push_back(conv(24, 32, 3, 2, 2));  // 3: H/8
  g.push_back(conv(32, 32, 3, 3, 2));  // 4: H/16
  g.push_back(conv(32, 32, 3, 4, 2));  // 5: H/32
  ConvNetLayer up4;                    // 6: resize(layer 4) to layer 3's size, + layer 3
  up4.op = ConvNetLayer::Op::Resize;
  up4.input = 4;
  up4.size_of = 3;
  up4.add = 3;
  g.push_back(up4);
  ConvNetLayer up5 = up4;  // 7: resize(layer 5) + layer 6
  up5.input = 5;
  up5.add = 6;
  g.push_back(up5);
  auto head = conv(32, 1, 1, 7, 1);  // 8: sigmoid head
  head.relu = false;
  head.sigmoid = true;
  g.push_back(head);
  auto cells = conv(1, 16, 8, -1, 8);  // 9: 8x8 cells of the image
  cells.padding = 0;
  g.push_back(cells);
  return g;
}

double relErr(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>() / std::max(1e-12, b.abs().max().item<double>());
}

class OneDnnConvNetTest : public ::testing::TestWithParam<bool> {
 protected:
  void SetUp() override {
    if (!oneDnnConvNetAvailable()) GTEST_SKIP() << "built without oneDNN (libdnnl-dev)";
  }
};

TEST_P(OneDnnConvNetTest, MatchesPlainLibTorchLayersOnBothHeads) {
  const bool wino = GetParam();
  const auto g = graph(wino);
  OneDnnConvNet net(g);
  torch::manual_seed(3);
  const torch::Tensor img = torch::rand({2, 1, 96, 120});
  const auto out = net.run(img, {3, 5});
  ASSERT_EQ(out.size(), 2u);
  torch::NoGradGuard ng;
  const auto r3 = reference(g, img, 3), r5 = reference(g, img, 5);
  ASSERT_EQ(out[0].sizes(), r3.sizes());
  ASSERT_EQ(out[1].sizes(), r5.sizes());
  std::cout << "layer 1: " << net.implementation(1) << ", layer 2: " << net.implementation(2) << "\n";
  // Winograd F(4x4, 3x3) rounds differently from direct convolution; both stay near fp32 precision.
  EXPECT_LT(relErr(out[0], r3), wino ? 1e-4 : 1e-5);
  EXPECT_LT(relErr(out[1], r5), wino ? 1e-4 : 1e-5);
  EXPECT_EQ(net.implementation(3).find("wino"), std::string::npos) << "1x1 layers are never Winograd";
  if (!wino) {
    EXPECT_EQ(net.implementation(1).find("wino"), std::string::npos);
  }
}

TEST_P(OneDnnConvNetTest, RunsOnlyTheRequestedBranchAndReplansOnNewShapes) {
  const auto g = graph(GetParam());
  OneDnnConvNet net(g);
  torch::manual_seed(4);
  const torch::Tensor a = torch::rand({1, 1, 64, 80}), b = torch::rand({1, 1, 40, 56});
  const auto both = net.run(a, {3, 5});
  const auto head = net.run(a, {3});
  EXPECT_EQ(net.implementation(4), "") << "the other head did not run";
  EXPECT_TRUE(torch::equal(head[0], both[0]));
  torch::NoGradGuard ng;
  for (int rep = 0; rep < 2; ++rep) {  // alternate shapes: each run plans for its own
    const auto ob = net.run(b, {5});
    EXPECT_LT(relErr(ob[0], reference(g, b, 5)), 1e-4);
    const auto oa = net.run(a, {5});
    EXPECT_TRUE(torch::equal(oa[0], both[1])) << "same input, same output";
  }
}

TEST(OneDnnConvNet, StridesSkipSumsResizesAndSigmoidMatchPlainLibTorch) {
  if (!oneDnnConvNetAvailable()) GTEST_SKIP() << "built without oneDNN (libdnnl-dev)";
  const auto g = pyramidGraph();
  OneDnnConvNet net(g);
  torch::manual_seed(5);
  // 200 x 264 is not a multiple of 32: the coarse levels round as the convolutions do.
  const torch::Tensor img = torch::rand({2, 1, 200, 264});
  const auto out = net.run(img, {8, 9, 7});
  torch::NoGradGuard ng;
  for (std::size_t j = 0; j < 3; ++j) {
    const int layer_index = std::vector<int>{8, 9, 7}[j];
    const auto r = reference(g, img, layer_index);
    ASSERT_EQ(out[j].sizes(), r.sizes()) << "layer " << layer_index;
    EXPECT_LT(relErr(out[j], r), 1e-5) << "layer " << layer_index << " (" << net.implementation(layer_index) << ")";
  }
  EXPECT_GT(out[0].min().item<float>(), 0.0f);
  EXPECT_LT(out[0].max().item<float>(), 1.0f);
}

// Channels-last graphs hand their outputs back in torch's channels-last format (the NHWC bytes,
// no reorder), with the same values as plain LibTorch layers.
TEST(OneDnnConvNet, ChannelsLastGraphReturnsChannelsLastTensors) {
  if (!oneDnnConvNetAvailable()) GTEST_SKIP() << "built without oneDNN (libdnnl-dev)";
  const auto g = pyramidGraph();
  OneDnnConvNet net(g, OneDnnConvNet::Layout::ChannelsLast);
  torch::manual_seed(6);
  const torch::Tensor img = torch::rand({2, 1, 200, 264});
  const auto out = net.run(img, {8, 7});
  torch::NoGradGuard ng;
  for (std::size_t j = 0; j < 2; ++j) {
    const int layer_index = std::vector<int>{8, 7}[j];
    const auto r = reference(g, img, layer_index);
    ASSERT_EQ(out[j].sizes(), r.sizes()) << "layer " << layer_index;
    EXPECT_TRUE(out[j].is_contiguous(torch::MemoryFormat::ChannelsLast)) << "layer " << layer_index;
    EXPECT_LT(relErr(out[j], r), 1e-5) << "layer " << layer_index << " (" << net.implementation(layer_index) << ")";
  }
}

// A many-channel image handed over channels-last (as XFeat's stem writes it) gives the same
// outputs as its contiguous copy, in both layouts, and alternating the two formats replans.
TEST(OneDnnConvNet, ChannelsLastImagesEqualTheirContiguousCopy) {
  if (!oneDnnConvNetAvailable()) GTEST_SKIP() << "built without oneDNN (libdnnl-dev)";
  torch::manual_seed(7);
  const std::vector<ConvNetLayer> g = {layer(24, 32, 3, -1, true, false, false),
                                       layer(32, 16, 1, 0, false, false, false)};
  const torch::Tensor plain = torch::rand({2, 24, 30, 47});
  const torch::Tensor nhwc = plain.contiguous(torch::MemoryFormat::ChannelsLast);
  ASSERT_FALSE(nhwc.is_contiguous());
  torch::NoGradGuard ng;
  const auto r = reference(g, plain, 1);
  for (const auto layout : {OneDnnConvNet::Layout::Blocked, OneDnnConvNet::Layout::ChannelsLast}) {
    OneDnnConvNet net(g, layout);
    for (int rep = 0; rep < 2; ++rep) {
      const auto a = net.run(nhwc, {1});
      const auto b = net.run(plain, {1});
      EXPECT_LT(relErr(a[0], r), 1e-5);
      EXPECT_TRUE(torch::equal(a[0], b[0]));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Kernels, OneDnnConvNetTest, ::testing::Values(true, false),
                         [](const ::testing::TestParamInfo<bool>& p) { return p.param ? "Winograd" : "Direct"; });

TEST(OneDnnConvNet, BadWiringAndInputsAreInputErrors) {
  if (!oneDnnConvNetAvailable()) GTEST_SKIP() << "built without oneDNN (libdnnl-dev)";
  torch::manual_seed(1);
  EXPECT_THROW(OneDnnConvNet({layer(1, 8, 3, 0, true, false, false)}), InputError);  // reads itself
  EXPECT_THROW(OneDnnConvNet({layer(1, 8, 3, -1, true, false, false), layer(4, 8, 3, 0, true, false, false)}),
               InputError);  // 4 input channels after a layer giving 8
  auto even = layer(1, 8, 3, -1, true, false, false);
  even.weight = torch::randn({8, 1, 2, 2});
  EXPECT_THROW(OneDnnConvNet({even}), InputError);  // an even kernel needs its padding given
  auto g = pyramidGraph();
  g[6].add = 2;  // adds an H/4 map to an H/8 one
  OneDnnConvNet mismatched(g);
  EXPECT_THROW(mismatched.run(torch::rand({1, 1, 64, 64}), {6}), InputError);
  g = pyramidGraph();
  g[6].size_of = 7;  // a later layer
  EXPECT_THROW(OneDnnConvNet{g}, InputError);
  g = pyramidGraph();
  g[8].relu = true;  // and sigmoid
  EXPECT_THROW(OneDnnConvNet{g}, InputError);
  OneDnnConvNet net({layer(1, 8, 3, -1, true, false, false)});
  EXPECT_THROW(net.run(torch::rand({1, 3, 16, 16}), {0}), InputError);  // 3 channels for a 1-channel layer
  EXPECT_THROW(net.run(torch::rand({1, 1, 16, 16}), {1}), InputError);  // no layer 1
}

}  // namespace
}  // namespace dlvins::dnn
