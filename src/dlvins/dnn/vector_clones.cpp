#include "dlvins/dnn/vector_clones.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <string>

namespace dlvins::dnn {
namespace {

int cpuLanes() {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
  if (__builtin_cpu_supports("x86-64-v4")) return 16;
  if (__builtin_cpu_supports("x86-64-v3")) return 8;
#endif
  return 4;
}

int clampLanes(int lanes) {
  const int cpu = cpuLanes();
  if (lanes <= 0) return cpu;
  return std::min(cpu, lanes >= 16 ? 16 : lanes >= 8 ? 8 : 4);
}

std::atomic<int>& lanesSetting() {
  static std::atomic<int> lanes{[] {
    const char* env = std::getenv("DLVINS_VECTOR_LANES");
    return clampLanes(env ? std::atoi(env) : 0);
  }()};
  return lanes;
}

}  // namespace

int vectorLanes() { return lanesSetting().load(std::memory_order_relaxed); }

int setVectorLanes(int lanes) {
  const int v = clampLanes(lanes);
  lanesSetting().store(v);
  return v;
}

}  // namespace dlvins::dnn
