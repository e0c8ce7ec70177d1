// LightGlue / LighterGlue matching times on the CPU: LightGlue at SuperPoint's size (9 layers,
// width 256, 4 heads; seeded random weights, adaptive off) at 256 and 512 keypoints, and
// LighterGlue from the shipped ONNX weights (3 layers, width 96) at 256 keypoints, one pair and a
// batch of 2. Prints median and p90 [ms]. Usage: lightglue_bench [reps] [threads].
// The end-to-end figure with real features is `dlvins bench match`.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/lightglue.h"
#include "dlvins/dnn/lightglue_matcher.h"

namespace {

namespace fs = std::filesystem;
using dlvins::frontend::MatchFeatures;

struct Times {
  double median = 0, p90 = 0;
};

template <class F>
Times timeMs(F&& f, int reps) {
  f();  // warm-up
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return {t[t.size() / 2], t[std::min(t.size() - 1, t.size() * 9 / 10)]};
}

/// b is a shifted, shuffled, perturbed copy of a (so that there are matches to find).
std::pair<MatchFeatures, MatchFeatures> features(int n, int dim, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(8, 743), uy(8, 471);
  std::normal_distribution<float> g;
  MatchFeatures a, b;
  a.width = b.width = 752, a.height = b.height = 480;
  a.descriptors.resize(n, dim);
  b.descriptors.resize(n, dim);
  std::vector<int> perm(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) perm[static_cast<std::size_t>(i)] = i;
  std::shuffle(perm.begin(), perm.end(), rng);
  for (int i = 0; i < n; ++i) {
    a.px.emplace_back(ux(rng), uy(rng));
    for (int j = 0; j < dim; ++j) a.descriptors(i, j) = g(rng);
    a.descriptors.row(i).normalize();
  }
  for (int k = 0; k < n; ++k) {
    const int s = perm[static_cast<std::size_t>(k)];
    b.px.push_back(a.px[static_cast<std::size_t>(s)] + Eigen::Vector2d(4, 3));
    for (int j = 0; j < dim; ++j) b.descriptors(k, j) = a.descriptors(s, j) + 0.05f * g(rng);
    b.descriptors.row(k).normalize();
  }
  return {a, b};
}

void report(const char* what, const Times& t) {
  std::printf("%-52s median %7.2f ms   p90 %7.2f ms\n", what, t.median, t.p90);
}

}  // namespace

int main(int argc, char** argv) {
  const int reps = argc > 1 ? std::atoi(argv[1]) : 20;
  const int threads = argc > 2 ? std::atoi(argv[2]) : 2;
  at::set_num_threads(threads);
  std::printf("threads %d, reps %d\n", at::get_num_threads(), reps);

  // LightGlue, SuperPoint's configuration, random weights in the released layout.
  const fs::path tmp = fs::temp_directory_path() / "dlvins_lightglue_bench";
  fs::create_directories(tmp);
  dlvins::dnn::LightGlueConfig sp;
  torch::manual_seed(0);
  dlvins::dnn::StateDict dict;
  for (const auto& [k, shape] : dlvins::dnn::LightGlue::parameterShapes(sp))
    dict[k] = k.find("ffn.1.weight") != std::string::npos ? torch::ones(shape)
                                                          : torch::randn(shape) / std::sqrt(double(shape.back()));
  dlvins::dnn::saveCheckpoint(dict, tmp / "superpoint_lightglue_random.pth");
  dlvins::frontend::MatcherOptions o;
  o.checkpoint = (tmp / "superpoint_lightglue_random.pth").string();
  o.depth_confidence = o.width_confidence = -1;
  dlvins::dnn::LightGlueMatcher lg(o, "superpoint");
  for (const int n : {256, 512}) {
    const auto [a, b] = features(n, 256, 1);
    report(("LightGlue 9x256 adaptive off, " + std::to_string(n) + " kpts, 1 pair").c_str(),
           timeMs([&] { lg.match(a, b); }, reps));
  }
  {
    const auto [a, b] = features(256, 256, 1);
    const auto [c, d] = features(256, 256, 2);
    report("LightGlue 9x256 adaptive off, 256 kpts, batch of 2", timeMs(
                                                                     [&] {
                                                                       lg.matchBatch({{&a, &b}, {&c, &d}});
                                                                     },
                                                                     reps));
  }

  const fs::path onnx = fs::path(DLVINS_SOURCE_DIR) / "../shared/models/xfeat/lighterglue_first3of6layers.onnx";
  if (!fs::exists(onnx)) {
    std::printf("skipping LighterGlue: %s not found\n", onnx.string().c_str());
    return 0;
  }
  dlvins::frontend::MatcherOptions lo;
  lo.checkpoint = onnx.string();
  dlvins::dnn::LightGlueMatcher lighter(lo, "xfeat");
  const auto [a, b] = features(256, 64, 3);
  const auto [c, d] = features(256, 64, 4);
  const auto one = timeMs([&] { lighter.match(a, b); }, reps * 5);
  const auto two = timeMs([&] { lighter.matchBatch({{&a, &b}, {&c, &d}}); }, reps * 5);
  report("LighterGlue ONNX 3x96, 256 kpts, 1 pair", one);
  report("LighterGlue ONNX 3x96, 256 kpts, batch of 2", two);
  std::printf("batch of 2 / 1 pair: %.2f\n", two.median / one.median);
  return 0;
}
