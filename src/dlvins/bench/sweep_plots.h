#pragma once
/// \file
/// What the sweep figures show, computed here (tools/plot_sweep.py only draws): per cell the mean
/// ATE and stage times, per axis the ablation curve points, per sequence the aligned trajectories
/// of the first repeat of every configuration against ground truth.

#include <nlohmann/json.hpp>

#include "dlvins/bench/run_task.h"

namespace dlvins::bench {

struct PlotOptions {
  std::string unit = "m";  ///< ATE unit in the figures: m | cm | mm
  bool trajectories = true;  ///< read the runs' trajectories for the trajectory grids
  std::size_t max_points = 2000;  ///< per trajectory in the grids (evenly thinned)
};

/// The description tools/plot_sweep.py draws: {"unit", "scale", "cells": [...], "axes": [...],
/// "trajectories": [...]}. Runs whose folders are gone are left out of the grids (named in
/// "missing").
nlohmann::json sweepPlotDescription(const std::vector<RunRecord>& rows, const PlotOptions& options);

}  // namespace dlvins::bench
