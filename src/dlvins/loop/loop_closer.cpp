#include "dlvins/loop/loop_closer.h"

#include "dlvins/config/option_registry.h"

namespace dlvins::loop {

void describeOptions(config::OptionScope& s, LoopOptions& o) {
  s.add("name", o.name, "loop closer (registry name, --loop; see --list-parts), none = odometry only");
}

Registry<LoopCloserFactory>& loopCloserRegistry() {
  static Registry<LoopCloserFactory> r("loop closer", "loop.name", [](Registry<LoopCloserFactory>& reg) {
    reg.add(
        "none", [](const io::Rig&, const LoopOptions&) { return std::unique_ptr<LoopCloser>(); }, "odometry only");
  });
  return r;
}

std::unique_ptr<LoopCloser> makeLoopCloser(const io::Rig& rig, const LoopOptions& options) {
  return loopCloserRegistry().get(options.name)(rig, options);
}

}  // namespace dlvins::loop
