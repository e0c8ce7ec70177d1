#pragma once
/// \file
/// One run of a sweep: `dlvins run` as a child process (time limit, log), then ATE (odometry and,
/// with a loop closer, loop-closed), RPE and the run's summary.json, into a RunRecord. The record
/// goes to `result.json` in the run's folder, which the sweep's database ingests.

#include <atomic>
#include <cmath>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "dlvins/bench/sweep_spec.h"

namespace dlvins::bench {

/// What a run gave. NaN where a figure does not exist (no loop closer, the run failed, ...).
struct RunRecord {
  std::string run_key;      ///< runKey(): the row's identity (resume)
  std::string config_hash;  ///< of the composed options (every key and value `dlvins run` uses)
  std::string config_json;  ///< those options, {key: value}
  std::string sweep, dataset, dataset_group, dataset_path, frontend, mode, loop, axes, label;
  std::string ground_truth, gt_format, align;  ///< how the run was judged
  double max_diff_s = NAN;
  int repeat = 0;
  bool failed = false;
  std::string failure_reason;  ///< the paper's rule (too few poses, non-finite, ATE > 5 % of path) or the crash
  double ate_odom_m = NAN, ate_loop_m = NAN, ate_loop_online_m = NAN;
  std::string loop_failure;  ///< the loop-closed trajectory's failure, when it failed alone
  double rpe_trans_m = NAN, rpe_rot_deg = NAN;
  double path_m = NAN;  ///< ground-truth path over the associated span
  double fps = NAN, wall_s = NAN, init_time_s = NAN;
  long frames = 0, poses = 0, resets = 0;
  nlohmann::json stages = nlohmann::json::object();  ///< summary.json's timing_ms: {stage: {mean, p95, max, count}}
  int exit_code = 0;
  std::string out_dir, version, machine, started_at, finished_at;
  bool cancelled = false;  ///< stopped by the sweep (Ctrl-C): not a result, never stored

  nlohmann::json toJson() const;
  static RunRecord fromJson(const nlohmann::json& j);
};

/// The run's identity and configuration, without running it: composes its options as `dlvins
/// run` will (configs, --set, axes) and hashes them. InputError for an unknown option or a value
/// out of range, naming the key.
RunRecord describeRun(const SweepSpec& spec, const RunSpec& run);

/// A row's identity: the configuration hash, the dataset (name, path, ground truth and its format,
/// alignment, tolerance), the RPE pairs and the repeat.
std::string runKey(const std::string& config_hash, const SweepSpec& spec, const SweepDataset& dataset, int repeat);

/// The run's folder: <out>/<dataset>/<frontend>_<mode>[_<loop>]_<hash of the run key>_r<repeat>.
std::filesystem::path runFolder(const std::filesystem::path& out_root, const RunRecord& record);

/// Runs it (the folder is emptied first), evaluates, writes result.json and returns the record.
/// A crash, a timeout or a missing trajectory is a failed record, not an exception; a run stopped
/// through `cancel` returns cancelled = true and writes no result.json.
/// `described` is describeRun's (or describeSweep's) record of `run`.
RunRecord executeRun(const SweepSpec& spec, const RunSpec& run, RunRecord described,
                     const std::filesystem::path& out_root, const std::filesystem::path& dlvins,
                     const std::atomic<bool>* cancel = nullptr);

/// "dlvins <git revision>" of the running binary's source tree, or its version.
std::string softwareVersion();
/// Host name, CPU model and core count.
std::string machineDescription();

}  // namespace dlvins::bench
