// ALIKED per-frame latency at EuRoC's 752x480 (edge-padded to 768x480 as the official demo does),
// per model, with and without the SDDH descriptor head, on 2 intra-op threads:
//   build/rel/bench/aliked_bench [--benchmark_filter=...]
// Stage timings (encoder, DKD, SDDH; with DLVINS_PROFILE=1 the encoder's stages) and SuperPoint
// (seeded random weights) are printed once before the benchmarks; DLVINS_THREADS, DLVINS_REPS,
// DLVINS_MODEL (one ALIKED model or "superpoint"), DLVINS_STAGES_ONLY=1 (skip the benchmarks).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>
#include <c10/core/InferenceMode.h>

#include "dlvins/dnn/aliked.h"
#include "dlvins/dnn/raco.h"
#include "dlvins/dnn/superpoint.h"
#include "dlvins/io/image_io.h"

namespace {

namespace fs = std::filesystem;
using dlvins::dnn::Aliked;

fs::path shared() { return fs::path(DLVINS_SOURCE_DIR).parent_path() / "shared"; }

struct Input {
  torch::Tensor batch;
  dlvins::dnn::ImageRegion region;
};

const Input& input() {
  static const Input in = [] {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(shared() / "data/euroc_MH_01_easy_clip/mav0/cam0/data"))
      files.push_back(e.path());
    std::sort(files.begin(), files.end());
    const auto img = dlvins::io::readGrayImage(files[100]);
    auto t =
        torch::from_blob(const_cast<std::uint8_t*>(img.pixels.data()), {1, 1, img.height, img.width}, torch::kUInt8)
            .to(torch::kFloat32)
            .div(255.0);
    t = at::replication_pad2d(t, {8, 8, 0, 0}).expand({1, 3, -1, -1}).contiguous();
    return Input{t, {8, 0, img.width, img.height}};
  }();
  return in;
}

const Aliked& model(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Aliked>> cache;
  auto& m = cache[name];
  const auto file = shared() / "models/aliked/libtorch_plain" / (name + ".plain.pth");
  if (!m) m = std::make_unique<Aliked>(name, dlvins::dnn::loadCheckpoint(file), file);
  return *m;
}

const std::vector<std::string> kModels = {"aliked-t16", "aliked-n16", "aliked-n16rot", "aliked-n32"};

void BM_Aliked(benchmark::State& state) {
  at::set_num_threads(2);
  const auto& net = model(kModels[static_cast<std::size_t>(state.range(0))]);
  dlvins::dnn::AlikedRunOptions opt;
  opt.descriptors = state.range(1) != 0;
  opt.dkd.top_k = static_cast<int>(state.range(2));
  opt.regions = {input().region};
  std::size_t n = 0;
  for (auto _ : state) {
    const auto out = net.forward(input().batch, opt);
    n = static_cast<std::size_t>(out[0].keypoints.size(0));
    benchmark::DoNotOptimize(out);
  }
  state.counters["keypoints"] = static_cast<double>(n);
  state.SetLabel(net.config().name + (opt.descriptors ? " +desc" : " nodesc"));
}
BENCHMARK(BM_Aliked)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1}, {1000}})
    ->Args({1, 1, -1})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

// RaCo's official weights are not available offline: seeded random weights of the official
// layout (latency does not depend on the values).
const dlvins::dnn::Raco& raco() {
  static const dlvins::dnn::Raco net = [] {
    torch::manual_seed(1);
    dlvins::dnn::StateDict d;
    for (const auto& s : dlvins::dnn::racoTensorSpecs(true))
      d["model." + s.key] =
          s.key.find("running_var") != std::string::npos ? torch::ones(s.shape) : torch::randn(s.shape) * 0.1;
    return dlvins::dnn::Raco(d, "random", true);
  }();
  return net;
}

void BM_Raco(benchmark::State& state) {
  at::set_num_threads(2);
  dlvins::dnn::RacoRunOptions opt;
  opt.max_keypoints = 1000;
  opt.descriptors = state.range(0) != 0;
  opt.ranker = state.range(1) != 0;
  opt.regions = {input().region};
  const auto& describer = model("aliked-n16");
  for (auto _ : state) benchmark::DoNotOptimize(raco().forward(input().batch, opt, &describer));
  state.SetLabel(std::string("raco+cov") + (opt.descriptors ? " +n16 desc" : "") + (opt.ranker ? " +ranker" : ""));
}
BENCHMARK(BM_Raco)->Args({0, 0})->Args({1, 0})->Args({0, 1})->Unit(benchmark::kMillisecond)->MinTime(2.0);

// Process CPU time [ms] (all threads): what a stage costs, robust to other processes' load.
// The encoder's profiling clock (process CPU time, or the wall clock with DLVINS_WALL_CLOCK=1) [ms].
double cpuMs() { return static_cast<double>(dlvins::dnn::profileClockNs()) * 1e-6; }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Stage timings: medians over DLVINS_REPS (default 11) frames, encoder stages one by one
// (DLVINS_PROFILE=1), then DKD (threshold mode, as the extractor runs it, and top-1000) and SDDH.
void printStages() {
  at::set_num_threads(std::getenv("DLVINS_THREADS") ? std::atoi(std::getenv("DLVINS_THREADS")) : 2);
  const int reps = std::getenv("DLVINS_REPS") ? std::atoi(std::getenv("DLVINS_REPS")) : 11;
  const bool stages = std::getenv("DLVINS_PROFILE") != nullptr;
  c10::InferenceMode guard;
  for (const auto& name : kModels) {
    if (std::getenv("DLVINS_MODEL") && name != std::getenv("DLVINS_MODEL")) continue;
    const auto& net = model(name);
    dlvins::dnn::DkdOptions dkd_th, dkd;
    dkd.top_k = 1000;
    std::vector<double> te, tdth, td, ts;
    std::vector<std::string> names;
    std::vector<std::vector<double>> st;
    for (int i = 0; i < reps + 1; ++i) {
      dlvins::dnn::StageTimes times;
      double t0 = cpuMs();
      const auto dense = net.encode(input().batch, stages ? &times : nullptr);
      const double e = cpuMs() - t0;
      t0 = cpuMs();
      const auto th = net.detect(dense, 0, dkd_th, input().region, {}, stages ? &times : nullptr);
      const double dth = cpuMs() - t0;
      t0 = cpuMs();
      const auto [kp, sc] = net.detect(dense, 0, dkd, input().region, {});
      const double d = cpuMs() - t0;
      t0 = cpuMs();
      const auto desc = net.describe(dense, 0, kp, input().region);
      const double s = cpuMs() - t0;
      if (i == 0) continue;
      te.push_back(e), tdth.push_back(dth), td.push_back(d), ts.push_back(s);
      if (st.empty()) st.resize(times.size());
      for (std::size_t k = 0; k < times.size() && k < st.size(); ++k) {
        if (names.size() <= k) names.emplace_back(times[k].first);
        st[k].push_back(times[k].second);
      }
    }
    std::printf(
        "%-14s (median of %d, %s ms) encoder %6.1f ms  DKD(th) %5.1f ms  DKD(1000) %5.1f ms  SDDH(1000) %5.1f ms\n",
        name.c_str(), reps, std::getenv("DLVINS_WALL_CLOCK") ? "wall" : "CPU", median(te), median(tdth), median(td),
        median(ts));
    for (std::size_t k = 0; k < st.size(); ++k) std::printf("    %-20s %7.2f ms\n", names[k].c_str(), median(st[k]));
  }
}

// SuperPoint v1 with seeded random weights of the official shapes (no official file offline;
// latency does not depend on the values), on the unpadded 752x480 grey frame.
dlvins::dnn::SuperPoint& superPoint() {
  static dlvins::dnn::SuperPoint net = [] {
    struct L {
      const char* name;
      int64_t in, out, k;
    };
    const L layers[] = {{"conv1a", 1, 64, 3},    {"conv1b", 64, 64, 3},   {"conv2a", 64, 64, 3},
                        {"conv2b", 64, 64, 3},   {"conv3a", 64, 128, 3},  {"conv3b", 128, 128, 3},
                        {"conv4a", 128, 128, 3}, {"conv4b", 128, 128, 3}, {"convPa", 128, 256, 3},
                        {"convPb", 256, 65, 1},  {"convDa", 128, 256, 3}, {"convDb", 256, 256, 1}};
    torch::manual_seed(7);
    dlvins::dnn::StateDict d;
    for (const auto& l : layers) {
      d[std::string(l.name) + ".weight"] =
          torch::randn({l.out, l.in, l.k, l.k}) * std::sqrt(2.0 / static_cast<double>(l.in * l.k * l.k));
      d[std::string(l.name) + ".bias"] = torch::randn({l.out}) * 0.01;
    }
    return dlvins::dnn::SuperPoint(d, "random");
  }();
  return net;
}

const torch::Tensor& greyFrame() {
  static const torch::Tensor t =
      input().batch.narrow(1, 0, 1).narrow(3, input().region.x0, input().region.width).contiguous();
  return t;
}

void printSuperPoint() {
  at::set_num_threads(std::getenv("DLVINS_THREADS") ? std::atoi(std::getenv("DLVINS_THREADS")) : 2);
  const int reps = std::getenv("DLVINS_REPS") ? std::atoi(std::getenv("DLVINS_REPS")) : 11;
  std::vector<double> cpu, wall;
  for (int i = 0; i < reps + 1; ++i) {
    const double c0 = cpuMs();
    const auto w0 = std::chrono::steady_clock::now();
    const auto f = superPoint().forward(greyFrame(), 256, false);
    if (i == 0) continue;
    cpu.push_back(cpuMs() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0).count());
  }
  std::vector<double> net;
  for (int i = 0; i < reps + 1; ++i) {
    const auto w0 = std::chrono::steady_clock::now();
    const auto raw = superPoint().forwardRaw(greyFrame(), false);
    if (i > 0) net.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0).count());
  }
  std::printf(
      "superpoint     (median of %d) 752x480, 256 kpts, no desc: CPU %6.1f ms  wall %6.1f ms (network %.1f ms; "
      "conv1b %s)\n",
      reps, median(cpu), median(wall), median(net), superPoint().implementation(1).c_str());
}

void BM_SuperPoint(benchmark::State& state) {
  at::set_num_threads(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(superPoint().forward(greyFrame(), 256, false));
  state.SetLabel("superpoint random weights, 256 kpts, no desc");
}
BENCHMARK(BM_SuperPoint)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

int main(int argc, char** argv) {
  if (!std::getenv("DLVINS_MODEL") || std::string(std::getenv("DLVINS_MODEL")) == "superpoint") printSuperPoint();
  printStages();
  if (std::getenv("DLVINS_STAGES_ONLY")) return 0;
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
