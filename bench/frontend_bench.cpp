// GFTT + LK front-end per frame on the real EuRoC clip (stereo, 752x480), images decoded up front.
// Run with and without a caching allocator to see the first-touch cost of this machine:
//   build/release/bench/frontend_bench
//   LD_PRELOAD=/usr/lib/x86_64-linux-gnu/libjemalloc.so.2 MALLOC_CONF=dirty_decay_ms:-1 build/release/bench/frontend_bench
#include <filesystem>
#include <vector>

#include <benchmark/benchmark.h>

#include "dlvins/frontend/track/lk_tracker.h"
#include "dlvins/io/euroc/euroc_reader.h"

namespace {

struct Clip {
  std::vector<dlvins::camera::CameraCalibration> cameras;
  std::vector<std::pair<dlvins::Image8U, dlvins::Image8U>> images;
  std::vector<dlvins::Timestamp> stamps;
};

const Clip& clip() {
  static const Clip c = [] {
    Clip out;
    const std::filesystem::path dir = std::filesystem::path(DLVINS_SOURCE_DIR).parent_path() / "shared/data/euroc_MH_01_easy_clip";
    dlvins::io::EurocReader reader(dir, {.end_s = 10.0});
    out.cameras = reader.cameras();
    while (auto m = reader.next())
      if (const auto* f = std::get_if<dlvins::ImageFrame>(&*m)) {
        out.images.emplace_back(f->images[0].get(), f->images[1].get());
        out.stamps.push_back(f->t_ns);
      }
    return out;
  }();
  return c;
}

void BM_GfttLkStereo(benchmark::State& state) {
  const Clip& c = clip();
  dlvins::frontend::TrackerOptions o;
  o.stereo = state.range(0) != 0;
  dlvins::frontend::LkTracker tracker(c.cameras, dlvins::frontend::makeExtractor("gftt"), o);
  std::size_t k = 0, features = 0;
  for (auto _ : state) {
    const auto& [left, right] = c.images[k % c.images.size()];
    const auto frame = tracker.track(c.stamps[k % c.stamps.size()] + static_cast<dlvins::Timestamp>(k / c.images.size()) * 100'000'000'000LL,
                                       k, {&left, &right});
    features += frame.cameras[0].size();
    ++k;
  }
  state.counters["features"] = benchmark::Counter(static_cast<double>(features), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_GfttLkStereo)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
