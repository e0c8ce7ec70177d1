#pragma once
/// \file
/// The paper's tables from a sweep's rows: accuracy (rows per sequence, columns per configuration,
/// stereo and mono, odometry and loop-closed; mean over repeats with its spread, failures as x,
/// best bold and second underlined, a median row per dataset group), runtime per stage,
/// frames/s per machine, the axis (ablation) table and the failures. Markdown, LaTeX or CSV.

#include <string>
#include <vector>

#include "dlvins/bench/run_task.h"

namespace dlvins::bench {

struct ReportOptions {
  std::string format = "markdown";  ///< markdown | latex | csv
  std::string unit = "m";           ///< ATE unit: m | cm | mm
  int precision = -1;               ///< decimals (-1: 3 for m, 2 for cm, 1 for mm)
  bool standalone = false;          ///< latex: a whole document (\documentclass ... \end{document})
};

/// One configuration on one sequence in one mode, over its repeats.
struct Cell {
  std::string dataset, group, mode, configuration;
  std::size_t runs = 0, failed = 0;   ///< repeats, and those that failed
  std::size_t loop_failed = 0;        ///< repeats whose loop-closed trajectory failed (or all, if the odometry did)
  double ate_mean = NAN, ate_std = NAN;            ///< over the repeats that did not fail [m]
  double ate_loop_mean = NAN, ate_loop_std = NAN;  ///< NaN without a loop closer
  double rpe_mean = NAN, fps_mean = NAN;
  bool hasLoop() const { return std::isfinite(ate_loop_mean) || loop_failed > 0; }
  /// The paper's mark: a configuration that failed on any repeat is a failure.
  bool isFailure() const { return failed > 0; }
};

/// The rows with labels that tell configurations apart: a label shared by runs of different
/// configuration hashes (an option changed between two sweeps into one database) gets " #<hash>",
/// a dataset name shared by different data or judging (path, ground truth, alignment) " #<n>".
std::vector<RunRecord> distinctLabels(std::vector<RunRecord> rows);

/// Groups rows into cells (dataset x mode x configuration), in first-appearance order.
std::vector<Cell> aggregate(const std::vector<RunRecord>& rows);

/// Renders every table (labels made distinct first). InputError for an unknown format or unit.
std::string renderReport(const std::vector<RunRecord>& rows, const ReportOptions& options);

}  // namespace dlvins::bench
