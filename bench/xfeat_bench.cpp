// XFeat stage timings at 752x480 (EuRoC): forward pass variants (LibTorch plain or channels-last, the
// oneDNN graph; 1 and 2 threads) and the
// keypoint selection. Prints per-configuration medians; the end-to-end figure is `dlvins bench extract`.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include "dlvins/dnn/learned_extractor.h"
#include "dlvins/dnn/xfeat.h"
#include "dlvins/dnn/xfeat_stem.h"
#include "dlvins/io/image_io.h"

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <class F>
double timeMs(F&& f, int reps) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return median(t);
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(DLVINS_SOURCE_DIR) / "../shared";
  const fs::path weights = root / "models/xfeat/xfeat_bnfused_from_onnx.pt";
  const fs::path image = root / "data/euroc_MH_01_easy_clip/mav0/cam0/data/1403636584763555584.png";
  if (!fs::exists(weights) || !fs::exists(image)) {
    std::printf("skipping: ../shared models or data not found\n");
    return 0;
  }
  const int reps = argc > 1 ? std::atoi(argv[1]) : 20;
  const dlvins::Image8U im = dlvins::io::readGrayImage(image);
  for (int threads : {1, 2}) {
    at::set_num_threads(threads);
    for (const std::string variant : {"libtorch", "libtorch channels-last", "onednn blocked", "onednn channels-last",
                                      "onednn channels-last, stem off"}) {
      const bool onednn = variant.rfind("onednn", 0) == 0;
      auto net = dlvins::dnn::XFeat::fromFile(weights);
      net->setChannelsLast(variant.find("channels-last") != std::string::npos);
      net->setOneDnn(onednn);
      net->setFusedStem(variant.find("stem off") == std::string::npos);
      if (onednn && net->implementation() != "onednn") continue;
      net->to(torch::kCPU);
      c10::InferenceMode guard;
      dlvins::dnn::InputGeometry g;
      const auto x = dlvins::dnn::preprocess({&im}, net->preprocessing(), false, torch::kCPU, g);
      for (int i = 0; i < 3; ++i) net->forward(x);
      const double fwd = timeMs([&] { net->forward(x); }, reps);
      const double det = timeMs([&] { net->detect(x, false); }, reps);
      std::printf("threads %d %-32s: forward %.2f ms, forward + selection %.2f ms\n", threads, variant.c_str(), fwd,
                  det);
    }
  }
  // The stem alone (XFeatStem; random weights of the official shapes: the time does not depend
  // on the values), and LibTorch's instance norm, which it replaces.
  {
    c10::InferenceMode guard;
    torch::manual_seed(1);
    const int ch[5] = {1, 4, 8, 8, 24};
    std::vector<std::pair<torch::Tensor, torch::Tensor>> b1;
    for (int l = 0; l < 4; ++l)
      b1.emplace_back(torch::randn({ch[l + 1], ch[l], 3, 3}) * 0.3, torch::randn({ch[l + 1]}) * 0.1);
    dlvins::dnn::XFeatStem stem(b1, torch::randn({24, 1, 1, 1}), torch::randn({24}));
    const auto x = torch::rand({1, 1, 480, 752});
    torch::Tensor normalized;
    for (int threads : {1, 2}) {
      at::set_num_threads(threads);
      for (int i = 0; i < 3; ++i) stem.run(x, normalized);
      const double t_stem = timeMs([&] { stem.run(x, normalized); }, reps);
      const double t_norm = timeMs(
          [&] {
            const auto mean = x.mean({2, 3}, true);
            const auto var = x.var({2, 3}, false, true);
            const auto y = (x - mean) * (var + 1e-5).rsqrt();
          },
          reps);
      std::printf("threads %d stem (instance norm, block1 + skip1) %.2f ms; LibTorch's instance norm alone %.2f ms\n",
                  threads, t_stem, t_norm);
    }
  }
  return 0;
}
