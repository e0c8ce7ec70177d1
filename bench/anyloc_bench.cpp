// AnyLoc's place-recognition path on the CPU: DINOv2 ViT-S/14 dense features per keyframe (seeded
// random weights in the official layout: the FLOPs of the released network) at several input
// widths on 2 and 1 threads, VLAD aggregation of one keyframe (K = 32 x 384 = 12,288-d), and a
// retrieval query over 1,000 database entries (int8 scan + exact re-rank) warm and with the caches
// flushed, beside a plain float scan. Prints median and p90 [ms].
// Usage: anyloc_bench [reps] [image]   (default image: the first frame of ../shared's EuRoC clip,
// else seeded noise, 752 x 480).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <ATen/Parallel.h>
#include <fmt/format.h>
#include <torch/torch.h>
#include <Eigen/Core>

#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/dinov2.h"
#include "dlvins/io/image_io.h"
#include "dlvins/loop/vlad/vlad.h"

namespace {

namespace fs = std::filesystem;

struct Times {
  double median = 0, p90 = 0;
};

template <class F>
Times timeMs(F&& f, int reps, const std::function<void()>& between = {}) {
  f();  // warm-up
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    if (between) between();
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return {t[t.size() / 2], t[std::min(t.size() - 1, t.size() * 9 / 10)]};
}

void report(const std::string& what, const Times& t) {
  std::printf("%-64s median %8.3f ms   p90 %8.3f ms\n", what.c_str(), t.median, t.p90);
}

dlvins::Image8U benchImage(int argc, char** argv) {
  fs::path file = argc > 2 ? fs::path(argv[2]) : fs::path();
  if (file.empty()) {
    const fs::path dir = fs::path(DLVINS_SOURCE_DIR) / "../shared/data/euroc_MH_01_easy_clip/mav0/cam0/data";
    std::error_code ec;
    if (fs::is_directory(dir, ec)) {
      std::vector<fs::path> pngs;
      for (const auto& e : fs::directory_iterator(dir))
        if (e.path().extension() == ".png") pngs.push_back(e.path());
      std::sort(pngs.begin(), pngs.end());
      if (!pngs.empty()) file = pngs.front();
    }
  }
  if (!file.empty()) {
    std::printf("image %s\n", file.string().c_str());
    return dlvins::io::readGrayImage(file);
  }
  std::printf("image: seeded noise 752 x 480\n");
  dlvins::Image8U im;
  im.width = 752;
  im.height = 480;
  im.pixels.resize(752 * 480);
  std::mt19937 rng(1);
  for (auto& p : im.pixels) p = static_cast<std::uint8_t>(rng() & 0xff);
  return im;
}

/// A ViT-S/14 checkpoint with the official names and shapes, seeded random values.
fs::path writeViTS(const fs::path& file) {
  torch::manual_seed(7);
  dlvins::dnn::StateDict d;
  for (const auto& [key, shape] : dlvins::dnn::dinov2ParameterShapes(dlvins::dnn::Dinov2Config{}))
    d[key] = shape.size() == 1 ? 0.1f * torch::randn(shape) + (key.find("weight") != std::string::npos ? 1.0f : 0.0f)
                               : torch::randn(shape) / std::sqrt(static_cast<float>(shape.back()));
  dlvins::dnn::saveCheckpoint(d, file);
  return file;
}

void benchDinov2(const dlvins::Image8U& image, int reps) {
  const fs::path file = writeViTS(fs::temp_directory_path() / "anyloc_bench_vits14.pth");
  std::printf("\nDINOv2 ViT-S/14 patchFeatures (layer 10 value; preprocessing included) on a %d x %d image\n",
              image.width, image.height);
  for (const int width : {224, 336, 448})
    for (const int threads : {2, 1}) {
      dlvins::dnn::Dinov2Options o;
      o.input_width = width;
      o.threads = threads;
      auto net = dlvins::dnn::Dinov2::load(file, o);
      std::vector<float> out;
      int rows = 0, cols = 0;
      const auto t = timeMs([&] { net->patchFeatures(image, out, rows, cols); }, reps);
      report(
          fmt::format("  width {} ({} x {} patches), {} thread{}", width, cols, rows, threads, threads > 1 ? "s" : ""),
          t);
    }
  fs::remove(file);
}

/// One image's patch features: its place's features plus noise of the given level, unit rows.
std::vector<float> view(const std::vector<float>& place, float noise, std::mt19937& rng) {
  std::normal_distribution<float> g;
  std::vector<float> f = place;
  const std::size_t d = 384;
  for (std::size_t r = 0; r < f.size() / d; ++r) {
    double s = 0.0;
    for (std::size_t j = 0; j < d; ++j) {
      float& x = f[r * d + j];
      x += noise * g(rng) / std::sqrt(static_cast<float>(d));
      s += static_cast<double>(x) * x;
    }
    for (std::size_t j = 0; j < d; ++j) f[r * d + j] = static_cast<float>(f[r * d + j] / std::sqrt(s));
  }
  return f;
}

void benchVlad(int reps) {
  const int dim = 384, k = 32, patches = 160, places = 100, entries = 1000;
  std::mt19937 rng(3);
  std::normal_distribution<float> g;
  // Dense features cluster (as DINOv2's do): 32 directions; a place's patches are noisy copies of
  // randomly chosen directions, a view of a place is a noisy copy of its patches.
  std::vector<float> dirs(static_cast<std::size_t>(k * dim));
  for (auto& x : dirs) x = g(rng);
  std::vector<std::vector<float>> place(places);
  std::vector<float> sample;
  for (auto& p : place) {
    p.resize(static_cast<std::size_t>(patches * dim));
    for (int r = 0; r < patches; ++r) {
      const auto c = static_cast<std::size_t>(rng() % static_cast<unsigned>(k));
      for (int j = 0; j < dim; ++j)
        p[static_cast<std::size_t>(r * dim + j)] =
            dirs[c * dim + static_cast<std::size_t>(j)] / std::sqrt(static_cast<float>(dim));
    }
    p = view(p, 0.8f, rng);
    sample.insert(sample.end(), p.begin(), p.begin() + 40 * dim);
  }
  const auto t0 = std::chrono::steady_clock::now();
  const auto vocab = dlvins::loop::VladVocabulary::fit(sample, dim, k, 50, 1);
  std::printf("\nVLAD (K = %d, %d-d features -> %zu-d)\n", k, dim, vocab.descriptorSize());
  std::printf("  k-means fit on %zu features: %.0f ms\n", sample.size() / dim,
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  std::vector<float> desc;
  const auto q_features = view(place[0], 0.5f, rng);
  report(fmt::format("  aggregate one keyframe ({} patches)", patches),
         timeMs([&] { vocab.aggregate(q_features.data(), patches, desc); }, reps * 10));

  // Database: 10 views per place with noise 0.2 .. 1.2 (similarities spread below and above 0.6).
  dlvins::loop::VladDatabase db(vocab.descriptorSize());
  std::vector<std::vector<float>> exact;
  std::uniform_real_distribution<float> level(0.2f, 1.2f);
  for (int i = 0; i < entries; ++i) {
    const auto f = view(place[static_cast<std::size_t>(i % places)], level(rng), rng);
    exact.push_back(vocab.aggregate(f.data(), patches));
    db.add(static_cast<std::uint64_t>(i), exact.back());
  }
  std::vector<std::vector<float>> queries;
  for (int i = 0; i < 16; ++i) {
    const auto f = view(place[static_cast<std::size_t>(i * 7 % places)], level(rng), rng);
    queries.push_back(vocab.aggregate(f.data(), patches));
  }
  {  // similarity of the best same-place and the best other-place entry, over the queries
    double same = 0.0, other = 0.0;
    for (std::size_t i = 0; i < queries.size(); ++i) {
      for (const auto& r : db.query(queries[i], 0, entries, -1.0)) {
        const bool is_same = static_cast<int>(r.entry) % places == static_cast<int>(i * 7 % places);
        if (is_same)
          same = std::max(same, r.similarity);
        else
          other = std::max(other, r.similarity);
      }
    }
    std::printf("  highest similarity over the queries: same place %.3f, other places %.3f\n", same, other);
  }
  std::size_t qi = 0, found = 0, reranked = 0, runs = 0;
  const auto query = [&] {
    const auto r = db.query(queries[qi++ % queries.size()], 5, entries - 50, 0.6);
    found += r.size();
    reranked += db.lastReranked();
    ++runs;
  };
  // A buffer larger than the last-level cache, walked between queries: the database comes from memory.
  std::vector<char> flush(256u << 20, 1);
  const auto evict = [&] {
    for (std::size_t i = 0; i < flush.size(); i += 64) flush[i] = static_cast<char>(flush[i] + 1);
  };
  std::printf("  database %d entries: int8 codes %.1f MB (+ float copy %.1f MB for the re-rank)\n", entries,
              entries * vocab.descriptorSize() / 1e6, entries * vocab.descriptorSize() * 4 / 1e6);
  report("  query (max 5, tau 0.60, 50 most recent excluded), warm", timeMs(query, reps * 10));
  report("  query, caches flushed before each", timeMs(query, reps * 5, evict));
  std::printf("  per query: %.2f results, %.1f entries re-ranked exactly of %d scanned\n",
              static_cast<double>(found) / runs, static_cast<double>(reranked) / runs, entries - 50);
  // Baseline: the plain float scan the int8 one replaces.
  double sink = 0.0;
  const auto plain = [&] {
    const auto& q = queries[qi++ % queries.size()];
    double best = -1.0;
    const Eigen::Map<const Eigen::VectorXf> qv(q.data(), static_cast<Eigen::Index>(q.size()));
    for (const auto& x : exact)
      best = std::max(best, static_cast<double>(qv.dot(Eigen::Map<const Eigen::VectorXf>(x.data(), qv.size()))));
    sink += best;
  };
  report("  baseline: float scan of every entry, warm", timeMs(plain, reps * 2));
  report("  baseline: float scan, caches flushed before each", timeMs(plain, reps * 2, evict));
  if (sink == 12345.0) std::printf(" ");
}

}  // namespace

int main(int argc, char** argv) {
  const int reps = argc > 1 ? std::atoi(argv[1]) : 10;
  std::printf("reps %d, LibTorch threads by default %d\n", reps, at::get_num_threads());
  benchVlad(reps);
  benchDinov2(benchImage(argc, argv), reps);
  return 0;
}
