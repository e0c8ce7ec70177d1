/// \file
/// The BoW place-recognition path of loop closure on simulator renders (752 x 480 EuRoC cam0, a
/// room that the default vocabulary never saw): BRIEF on 500 GFTT corners, the vocabulary
/// transform of ~500 descriptors (with the direct index, as for matching), and the query of a
/// database of 1,000 keyframes. The figure of the issue, "BoW query" = transform + query, has a
/// target of at most 5 ms; it is printed at the end with the recall of the queries (each query
/// is a view 10 cm and 3 degrees off one keyframe: its top hit should be that keyframe or one of
/// its path neighbours). Single-threaded. Setup renders 1,050 images (~15 s).
///
/// The vocabulary: the default one in the model roots (the build makes it in <build>/models) when present,
/// otherwise one trained here on renders of another room (k 10, levels 5), which is said.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "dlvins/camera/camera_model.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/loop/bow/bow.h"
#include "dlvins/sim/renderer.h"
#include "dlvins/sim/world.h"

namespace {

using dlvins::Image8U;
using dlvins::SE3;
namespace loop = dlvins::loop;
namespace dnn = dlvins::dnn;

constexpr int kKeyframes = 1000;
constexpr int kQueries = 50;
constexpr int kCorners = 500;

/// Three laps of a 4 x 3 m figure of eight at different heights and headings: 1,000 distinct
/// keyframe poses that revisit the same places, like a long sequence.
std::vector<Eigen::Vector3d> path(int n) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) {
    const double s = 3.0 * 2.0 * M_PI * i / n;
    p.emplace_back(2.0 * std::sin(s), 1.5 * std::sin(2.0 * s), 1.1 + 0.2 * std::floor(s / (2.0 * M_PI)));
  }
  return p;
}

SE3 lookAt(const Eigen::Vector3d& position, Eigen::Vector3d forward) {
  forward.normalize();
  Eigen::Vector3d x = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Matrix3d R;
  R << x, forward.cross(x), forward;
  return SE3(R, position);
}

SE3 keyframePose(const std::vector<Eigen::Vector3d>& p, int i, double yaw = 0.0, double side = 0.0) {
  const int n = static_cast<int>(p.size());
  // Heading: along the path, turned by a lap-dependent offset so the laps look around differently.
  const double lap_yaw = 0.35 * ((3 * i) / n) - 0.35;
  Eigen::Vector3d forward = (p[static_cast<std::size_t>((i + 1) % n)] - p[static_cast<std::size_t>(i)]).normalized();
  forward = Eigen::AngleAxisd(lap_yaw + yaw, Eigen::Vector3d::UnitZ()) * forward;
  const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(forward).normalized();
  return lookAt(p[static_cast<std::size_t>(i)] + side * left, forward - 0.2 * Eigen::Vector3d::UnitZ());
}

std::shared_ptr<const dlvins::camera::CameraModel> eurocCam0() {
  return dlvins::camera::makeCameraModel(
      "pinhole-radtan", 752, 480,
      {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05});
}

class Renders {
 public:
  Renders(std::uint64_t seed, const std::vector<Eigen::Vector3d>& positions) {
    dlvins::sim::WorldOptions options;
    options.seed = seed;
    renderer_ = std::make_unique<dlvins::sim::Renderer>(dlvins::sim::World::build(positions, options), eurocCam0());
  }
  const Image8U& render(const SE3& T_W_C) {
    renderer_->renderRadiance(std::span<const SE3>(&T_W_C, 1), radiance_, nullptr);
    renderer_->expose(radiance_, dlvins::sim::PhotometricOptions{}, rng_, image_);
    return image_;
  }

 private:
  std::unique_ptr<dlvins::sim::Renderer> renderer_;
  std::vector<float> radiance_;
  Image8U image_;
  std::mt19937_64 rng_{1};
};

struct Setup {
  loop::Vocabulary vocabulary;
  std::string vocabulary_source;
  std::unique_ptr<loop::BowDatabase> database;
  std::vector<std::vector<loop::BriefDescriptor>> queries;
  std::vector<int> query_source;  ///< keyframe each query was taken near
  Image8U image;                  ///< one keyframe image, for the BRIEF benchmark
  double descriptors_per_query = 0.0;
};

Setup& setup() {
  static Setup s = [] {
    Setup out;
    const loop::BriefExtractor brief;
    std::vector<Eigen::Vector2d> px;
    std::vector<loop::BriefDescriptor> d;
    if (const auto file =
            loop::findDefaultVocabulary(dnn::modelRoots(""))) {
      out.vocabulary = loop::Vocabulary::load(*file);
      out.vocabulary_source = file->string();
    } else {
      const auto positions = path(400);
      Renders training(4321, positions);
      std::vector<std::vector<loop::BriefDescriptor>> images;
      for (int i = 0; i < 400; ++i) {
        brief.detectAndCompute(training.render(keyframePose(positions, i)), kCorners, px, d);
        images.push_back(d);
      }
      out.vocabulary = loop::Vocabulary::train(images, 10, 5);
      out.vocabulary_source = "trained here on 400 renders of room seed 4321 (no default vocabulary found)";
    }
    const auto positions = path(kKeyframes);
    Renders scene(77, positions);
    out.database = std::make_unique<loop::BowDatabase>(out.vocabulary);
    loop::BowVector bow;
    loop::FeatureVector direct;
    for (int i = 0; i < kKeyframes; ++i) {
      const Image8U& image = scene.render(keyframePose(positions, i));
      if (i == 0) out.image = image;
      brief.detectAndCompute(image, kCorners, px, d);
      out.vocabulary.transform(d, bow, direct);
      out.database->add(static_cast<std::uint64_t>(i), bow);
    }
    std::mt19937_64 rng(5);
    for (int q = 0; q < kQueries; ++q) {
      const int i = static_cast<int>(rng() % kKeyframes);
      brief.detectAndCompute(scene.render(keyframePose(positions, i, 3.0 * M_PI / 180.0, 0.10)), kCorners, px, d);
      out.queries.push_back(d);
      out.query_source.push_back(i);
      out.descriptors_per_query += static_cast<double>(d.size()) / kQueries;
    }
    return out;
  }();
  return s;
}

void BM_BriefDetectAndCompute(benchmark::State& state) {
  const Setup& s = setup();
  const loop::BriefExtractor brief;
  std::vector<Eigen::Vector2d> px;
  std::vector<loop::BriefDescriptor> d;
  for (auto _ : state) {
    brief.detectAndCompute(s.image, kCorners, px, d);
    benchmark::DoNotOptimize(d.data());
  }
  state.counters["corners"] = static_cast<double>(d.size());
}

void BM_Transform(benchmark::State& state) {
  const Setup& s = setup();
  loop::BowVector bow;
  loop::FeatureVector direct;
  std::size_t q = 0;
  for (auto _ : state) {
    s.vocabulary.transform(s.queries[q++ % s.queries.size()], bow, direct);
    benchmark::DoNotOptimize(bow.words.data());
  }
}

void BM_DatabaseQuery1000(benchmark::State& state) {
  const Setup& s = setup();
  std::vector<loop::BowVector> bows(s.queries.size());
  for (std::size_t q = 0; q < s.queries.size(); ++q) s.vocabulary.transform(s.queries[q], bows[q]);
  std::size_t q = 0;
  for (auto _ : state) {
    auto r = s.database->query(bows[q++ % bows.size()], 4, kKeyframes);
    benchmark::DoNotOptimize(r.data());
  }
}

void BM_BowQuery1000(benchmark::State& state) {
  const Setup& s = setup();
  loop::BowVector bow;
  loop::FeatureVector direct;
  std::size_t q = 0;
  for (auto _ : state) {
    s.vocabulary.transform(s.queries[q++ % s.queries.size()], bow, direct);
    auto r = s.database->query(bow, 4, kKeyframes);
    benchmark::DoNotOptimize(r.data());
  }
}

/// Start-up cost of the default vocabulary (read, checksum, tree checks).
void BM_LoadVocabulary(benchmark::State& state) {
  const auto file = loop::findDefaultVocabulary(dnn::modelRoots(""));
  if (!file) {
    state.SkipWithError("no default vocabulary");
    return;
  }
  for (auto _ : state) {
    const loop::Vocabulary v = loop::Vocabulary::load(*file);
    benchmark::DoNotOptimize(v.words());
  }
}

BENCHMARK(BM_LoadVocabulary)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BriefDetectAndCompute)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Transform)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DatabaseQuery1000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BowQuery1000)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  const auto t0 = std::chrono::steady_clock::now();
  const Setup& s = setup();
  std::printf(
      "setup: %zu keyframes, %zu queries (%.0f descriptors each), %.1f s; vocabulary %s (k %d, levels %d, "
      "%zu words)\n",
      s.database->size(), s.queries.size(), s.descriptors_per_query,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), s.vocabulary_source.c_str(),
      s.vocabulary.k(), s.vocabulary.levels(), s.vocabulary.words());
  benchmark::RunSpecifiedBenchmarks();

  // The figure: every query timed alone (transform + query), median and worst of 20 rounds.
  std::vector<double> ms;
  int found = 0;
  loop::BowVector bow;
  loop::FeatureVector direct;
  for (int round = 0; round < 20; ++round)
    for (std::size_t q = 0; q < s.queries.size(); ++q) {
      const auto a = std::chrono::steady_clock::now();
      s.vocabulary.transform(s.queries[q], bow, direct);
      const auto r = s.database->query(bow, 4, kKeyframes);
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
      if (round == 0 && !r.empty() && std::abs(static_cast<int>(r[0].entry) - s.query_source[q]) <= 2) ++found;
    }
  std::sort(ms.begin(), ms.end());
  std::printf(
      "BoW query (transform of %.0f descriptors + query of %zu keyframes): median %.3f ms, p99 %.3f ms, max "
      "%.3f ms (target <= 5 ms): %s; top hit = the source keyframe +-2 for %d of %zu queries\n",
      s.descriptors_per_query, s.database->size(), ms[ms.size() / 2], ms[ms.size() * 99 / 100], ms.back(),
      ms[ms.size() * 99 / 100] <= 5.0 ? "met" : "MISSED", found, s.queries.size());
  benchmark::Shutdown();
  return 0;
}
