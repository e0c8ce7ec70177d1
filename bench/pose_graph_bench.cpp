/// \file
/// Solve time of the 4-DoF pose graph: 1,000 keyframes (five laps of a 20 m-radius circle, 0.63 m
/// apart, odometry drifting in yaw, scale and height), 4 sequential edges each, 20 true loops (five
/// per revisiting lap, laps 2-5, onto lap 1). Times are per optimize(), in milliseconds, single-threaded.
///  - Cold: the first optimize() after all keyframes and loops were added (nodes start at the drifted
///    odometry: the largest correction).
///  - Cold + false loop: the same with one false loop that passes the odometry gate (one more solve).
///  - Incremental: one more keyframe and one more loop after a cold optimize (the steady state of a
///    loop closer that optimizes on each new loop; nodes warm-started).
/// Target: at most 50 ms for 1,000 keyframes.

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "dlvins/loop/pose_graph/four_dof_factor.h"
#include "dlvins/loop/pose_graph/pose_graph.h"

namespace {

using dlvins::SE3;
using dlvins::loop::PoseGraph;
using dlvins::loop::PoseGraphSummary;
using dlvins::loop::rotationZ;

constexpr int kPerLap = 200;
constexpr int kKeyframes = 1000;

SE3 truePose(int k) {
  const double theta = 2.0 * std::numbers::pi * k / kPerLap;
  const double radius = 20.0 + 0.2 * (k / kPerLap);
  return {rotationZ(theta + std::numbers::pi / 2),
          Eigen::Vector3d(radius * std::cos(theta), radius * std::sin(theta), 0.5 * std::sin(3.0 * theta))};
}

struct Scenario {
  std::vector<SE3> truth, odom;
};

Scenario makeScenario(int keyframes) {
  Scenario s;
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 0.002);
  for (int k = 0; k < keyframes; ++k) s.truth.push_back(truePose(k));
  s.odom.push_back(s.truth[0]);
  for (int k = 1; k < keyframes; ++k) {
    const auto K = static_cast<std::size_t>(k);
    const Eigen::Vector3d step =
        s.truth[K - 1].rotation().transpose() * (s.truth[K].translation() - s.truth[K - 1].translation());
    const Eigen::Vector3d t = s.odom.back().translation() +
                              s.odom.back().rotation() * (1.003 * step + Eigen::Vector3d(n(rng), n(rng), n(rng))) +
                              Eigen::Vector3d(0.0, 0.0, 0.002);
    s.odom.emplace_back(Eigen::Matrix3d(rotationZ(5e-4 * k) * s.truth[K].rotation()), t);
  }
  return s;
}

SE3 relative(const Scenario& s, int m, int q) {
  return s.truth[static_cast<std::size_t>(m)].inverse() * s.truth[static_cast<std::size_t>(q)];
}

/// Sequential sigmas for this odometry: its drift is systematic and large (0.8 mrad of yaw and
/// 0.3 % of scale per metre, 2 mm of height per keyframe; 0.5 rad of yaw over the five laps), well
/// beyond the defaults' drift model, which would switch some of the true loops off.
dlvins::loop::PoseGraphOptions driftingOdometry() {
  dlvins::loop::PoseGraphOptions o;
  o.sequential_sigma_m_per_m = 0.05;
  o.sequential_sigma_yaw_rad_per_m = 0.02;
  return o;
}

/// The graph with all keyframes and 20 loops: laps 2-5 each revisit lap 1 at four places.
PoseGraph build(const Scenario& s, int keyframes, bool false_loop) {
  PoseGraph g(driftingOdometry());
  for (int k = 0; k < keyframes; ++k) g.addKeyframe(static_cast<std::uint64_t>(k), s.odom[static_cast<std::size_t>(k)]);
  for (int lap = 1; lap < 5; ++lap)
    for (const int at : {10, 60, 110, 160, 195}) {
      const int q = lap * kPerLap + at;
      if (q < keyframes) g.addLoop(static_cast<std::uint64_t>(at), static_cast<std::uint64_t>(q), relative(s, at, q));
    }
  if (false_loop)  // a revisit put 2 m to the side: passes the gate, fails the consistency check
    g.addLoop(100, 300, relative(s, 100, 300) * SE3(rotationZ(0.2), Eigen::Vector3d(0.0, 2.0, 0.0)));
  return g;
}

void report(benchmark::State& state, const PoseGraphSummary& s, const PoseGraph& g) {
  state.counters["keyframes"] = static_cast<double>(g.size());
  state.counters["loops_active"] = s.loops_active;
  state.counters["loops_rejected"] = s.loops_rejected;
  state.counters["iterations"] = s.iterations;
  state.counters["solves"] = s.solves;
}

void BM_Cold(benchmark::State& state, bool false_loop) {
  const Scenario s = makeScenario(kKeyframes);
  PoseGraphSummary last;
  for (auto _ : state) {
    state.PauseTiming();
    PoseGraph g = build(s, kKeyframes, false_loop);
    state.ResumeTiming();
    last = g.optimize();
    benchmark::DoNotOptimize(last);
    state.PauseTiming();
    report(state, last, g);
    // g's destruction stays outside the timed region.
    { PoseGraph gone = std::move(g); }
    state.ResumeTiming();
  }
}
BENCHMARK_CAPTURE(BM_Cold, loops20, false)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK_CAPTURE(BM_Cold, loops20_plus_false, true)->Unit(benchmark::kMillisecond)->Iterations(20);

void BM_Incremental(benchmark::State& state) {
  const Scenario s = makeScenario(kKeyframes + 1);
  for (auto _ : state) {
    state.PauseTiming();
    PoseGraph g = build(s, kKeyframes, false);
    g.optimize();
    g.addKeyframe(kKeyframes, s.odom.back());
    g.addLoop(kKeyframes - 4 * kPerLap, kKeyframes, relative(s, kKeyframes - 4 * kPerLap, kKeyframes));
    state.ResumeTiming();
    const PoseGraphSummary last = g.optimize();
    benchmark::DoNotOptimize(last);
    state.PauseTiming();
    report(state, last, g);
    { PoseGraph gone = std::move(g); }
    state.ResumeTiming();
  }
}
BENCHMARK(BM_Incremental)->Unit(benchmark::kMillisecond)->Iterations(20);

void BM_AddKeyframes(benchmark::State& state) {
  const Scenario s = makeScenario(kKeyframes);
  for (auto _ : state) {
    PoseGraph g = build(s, kKeyframes, false);
    benchmark::DoNotOptimize(g.size());
  }
}
BENCHMARK(BM_AddKeyframes)->Unit(benchmark::kMillisecond)->Iterations(20);

}  // namespace

BENCHMARK_MAIN();
