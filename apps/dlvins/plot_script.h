#pragma once

namespace dlvins::app {
/// tools/plot_trajectories.py, embedded at build time.
const char* plotScript();
}  // namespace dlvins::app
