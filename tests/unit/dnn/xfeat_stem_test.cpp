// XFeat's fused stem (instance norm, block1 + skip1 in streaming kernels) against the same layers
// in LibTorch.

#include "dlvins/dnn/xfeat_stem.h"
#include "dlvins/dnn/vector_clones.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

namespace dlvins::dnn {
namespace {

struct Weights {
  std::vector<std::pair<torch::Tensor, torch::Tensor>> block1;
  torch::Tensor skip_w, skip_b;
};

Weights randomWeights(int seed) {
  torch::manual_seed(seed);
  Weights w;
  const int ch[5] = {1, 4, 8, 8, 24};
  for (int l = 0; l < 4; ++l)
    w.block1.emplace_back(torch::randn({ch[l + 1], ch[l], 3, 3}) * std::sqrt(2.0 / (9.0 * ch[l])),
                          torch::randn({ch[l + 1]}) * 0.2);
  w.skip_w = torch::randn({24, 1, 1, 1});
  w.skip_b = torch::randn({24}) * 0.2;
  return w;
}

// XFeatModel's InstanceNorm2d(1): per image, biased variance, eps 1e-5.
torch::Tensor instanceNorm(const torch::Tensor& image) {
  return (image - image.mean({2, 3}, true)) * (image.var({2, 3}, false, true) + 1e-5).rsqrt();
}

// XFeatModel: x1 = block1(x) (conv, ReLU; strides 1, 2, 1, 2), x1 + skip1(x) (AvgPool2d(4, 4), 1x1).
torch::Tensor reference(const Weights& w, const torch::Tensor& x) {
  torch::Tensor y = x;
  const int stride[4] = {1, 2, 1, 2};
  for (int l = 0; l < 4; ++l)
    y = torch::relu(torch::conv2d(y, w.block1[static_cast<std::size_t>(l)].first,
                                  w.block1[static_cast<std::size_t>(l)].second, stride[l], 1));
  return y + torch::conv2d(torch::avg_pool2d(x, 4, 4), w.skip_w, w.skip_b);
}

double relErr(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>() / b.abs().max().item<double>();
}

// Sizes whose rows end inside a vector (188 = 11 x 16 + 12 outputs, odd half-widths), a tiny
// one (one band), a stereo batch; one and two threads (bands start mid-image, with their halo).
TEST(XFeatStem, MatchesLibTorchLayers) {
  const Weights w = randomWeights(21);
  XFeatStem stem(w.block1, w.skip_w, w.skip_b);
  torch::NoGradGuard ng;
  const int threads = at::get_num_threads();
  // Every vector width this CPU has (16 AVX-512, 8 AVX2, 4 baseline), with 1 and 2 threads.
  for (const int lanes : {16, 8, 4})
    for (const int t : {1, 2}) {
      const int used = setVectorLanes(lanes);
      at::set_num_threads(t);
      for (const auto& shape :
           std::vector<std::vector<int64_t>>{{2, 1, 480, 752}, {1, 1, 40, 56}, {1, 1, 8, 12}, {2, 1, 96, 200}}) {
        torch::manual_seed(static_cast<uint64_t>(shape[2] + t));
        // An image-like input: [0, 1] with a gradient, so that its mean and variance matter.
        const torch::Tensor image = torch::rand(shape) * 0.5 + torch::linspace(0.0, 0.5, shape[3]).view({1, 1, 1, -1});
        torch::Tensor normalized;
        const torch::Tensor got = stem.run(image, normalized).clone();
        const torch::Tensor x = instanceNorm(image);
        ASSERT_EQ(normalized.sizes(), x.sizes());
        EXPECT_LT((normalized - x).abs().max().item<double>(), 1e-5);
        const torch::Tensor want = reference(w, x);
        ASSERT_EQ(got.sizes(), want.sizes());
        EXPECT_TRUE(got.is_contiguous(torch::MemoryFormat::ChannelsLast));
        EXPECT_LT(relErr(got, want), 2e-6)
            << shape[2] << "x" << shape[3] << ", " << t << " threads, " << used << " lanes";
        // Every output: the zero padding at all four borders is honoured, not only on average.
        EXPECT_LT((got - want).abs().max().item<double>(), 1e-5) << shape[2] << "x" << shape[3];
        torch::Tensor again;
        EXPECT_TRUE(torch::equal(stem.run(image, again), got)) << "the same input gives the same output";
      }
    }
  at::set_num_threads(threads);
  setVectorLanes(0);
}

TEST(XFeatStem, BadShapesThrow) {
  Weights w = randomWeights(22);
  XFeatStem stem(w.block1, w.skip_w, w.skip_b);
  torch::Tensor n;
  EXPECT_THROW(stem.run(torch::zeros({1, 3, 16, 16}), n), std::invalid_argument);
  EXPECT_THROW(stem.run(torch::zeros({1, 1, 18, 16}), n), std::invalid_argument);
  EXPECT_THROW(stem.run(torch::zeros({16, 16}), n), std::invalid_argument);
  w.block1[2].first = torch::zeros({8, 4, 3, 3});
  EXPECT_THROW(XFeatStem(w.block1, w.skip_w, w.skip_b), std::invalid_argument);
}

}  // namespace
}  // namespace dlvins::dnn
