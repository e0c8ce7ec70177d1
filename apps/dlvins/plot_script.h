#pragma once

namespace dlvins::app {
/// tools/plot_trajectories.py, embedded at build time.
const char* plotScript();
/// tools/plot_sweep.py, embedded at build time.
const char* sweepPlotScript();
}  // namespace dlvins::app
