/// \file
/// Render speed of the simulator: renderRadiance + expose of one 752x480 EuRoC cam0 image in the
/// "room" and "hall" worlds, single-threaded (the sequence writer renders frames on several threads).
/// Times are per image, in milliseconds.

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "dlvins/camera/camera_model.h"
#include "dlvins/sim/renderer.h"
#include "dlvins/sim/world.h"

namespace {

using dlvins::SE3;
using dlvins::sim::Renderer;
using dlvins::sim::World;

/// A 4 x 3 m figure of eight at 1-1.6 m height, like a hand-held or MAV sequence.
std::vector<Eigen::Vector3d> figureEight(int n) {
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < n; ++i) {
    const double s = 2.0 * M_PI * i / n;
    positions.emplace_back(2.0 * std::sin(s), 1.5 * std::sin(2.0 * s), 1.3 + 0.3 * std::sin(3.0 * s));
  }
  return positions;
}

/// Camera poses along the path, looking along the direction of travel, slightly down.
std::vector<SE3> cameraPoses(const std::vector<Eigen::Vector3d>& positions, int count) {
  std::vector<SE3> poses;
  const int n = static_cast<int>(positions.size());
  for (int k = 0; k < count; ++k) {
    const int i = k * n / count;
    const Eigen::Vector3d forward = (positions[(i + 1) % n] - positions[i]).normalized();
    const Eigen::Vector3d z = (forward - 0.2 * Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;
    R << x, y, z;
    poses.emplace_back(R, positions[i]);
  }
  return poses;
}

struct Scene {
  std::shared_ptr<const World> world;
  std::unique_ptr<Renderer> renderer;
  std::vector<SE3> poses;
};

Scene makeScene(const char* name) {
  const std::vector<Eigen::Vector3d> positions = figureEight(2000);
  dlvins::sim::WorldOptions options;
  options.name = name;
  Scene scene;
  scene.world = World::build(positions, options);
  std::shared_ptr<const dlvins::camera::CameraModel> camera = dlvins::camera::makeCameraModel(
      "pinhole-radtan", 752, 480,
      {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05});
  scene.renderer = std::make_unique<Renderer>(scene.world, camera);
  scene.poses = cameraPoses(positions, 64);
  return scene;
}

void renderAndExpose(benchmark::State& state, const char* name, int poses_per_image) {
  const Scene scene = makeScene(name);
  std::vector<float> radiance;
  dlvins::Image8U image;
  std::mt19937_64 rng(7);
  const dlvins::sim::PhotometricOptions photometric;
  std::size_t k = 0;
  for (auto _ : state) {
    std::vector<SE3> blur;
    for (int p = 0; p < poses_per_image; ++p)
      blur.push_back(scene.poses[(k + static_cast<std::size_t>(p)) % scene.poses.size()]);
    scene.renderer->renderRadiance(blur, radiance, nullptr);
    scene.renderer->expose(radiance, photometric, rng, image);
    benchmark::DoNotOptimize(image.pixels.data());
    k = (k + 1) % scene.poses.size();
  }
  state.SetLabel(name);
}

void renderOnly(benchmark::State& state, const char* name) {
  const Scene scene = makeScene(name);
  std::vector<float> radiance, range;
  std::size_t k = 0;
  for (auto _ : state) {
    scene.renderer->renderRadiance(std::span<const SE3>(&scene.poses[k], 1), radiance, &range);
    benchmark::DoNotOptimize(radiance.data());
    k = (k + 1) % scene.poses.size();
  }
}

void exposeOnly(benchmark::State& state) {
  const Scene scene = makeScene("room");
  std::vector<float> radiance;
  scene.renderer->renderRadiance(std::span<const SE3>(&scene.poses[0], 1), radiance, nullptr);
  dlvins::Image8U image;
  std::mt19937_64 rng(7);
  const dlvins::sim::PhotometricOptions photometric;
  for (auto _ : state) {
    scene.renderer->expose(radiance, photometric, rng, image);
    benchmark::DoNotOptimize(image.pixels.data());
  }
}

void buildWorld(benchmark::State& state, const char* name) {
  const std::vector<Eigen::Vector3d> positions = figureEight(2000);
  dlvins::sim::WorldOptions options;
  options.name = name;
  for (auto _ : state) benchmark::DoNotOptimize(World::build(positions, options).get());
}

}  // namespace

BENCHMARK_CAPTURE(renderAndExpose, room, "room", 1)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(renderAndExpose, hall, "hall", 1)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_CAPTURE(renderAndExpose, room_blur3, "room", 3)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_CAPTURE(renderOnly, room, "room")->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_CAPTURE(renderOnly, hall, "hall")->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(exposeOnly)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_CAPTURE(buildWorld, room, "room")->Unit(benchmark::kMillisecond)->Iterations(5);
BENCHMARK_CAPTURE(buildWorld, hall, "hall")->Unit(benchmark::kMillisecond)->Iterations(5);

BENCHMARK_MAIN();
