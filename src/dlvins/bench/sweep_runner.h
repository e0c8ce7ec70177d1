#pragma once
/// \file
/// Running a sweep: every run checked and described first (an unknown option or part stops the
/// sweep before any run), runs already in the database skipped (resume), result files of
/// interrupted or cluster runs ingested, the rest run on a local process pool or a Slurm array.

#include <atomic>
#include <filesystem>
#include <functional>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "dlvins/bench/result_store.h"
#include "dlvins/bench/run_task.h"
#include "dlvins/bench/sweep_spec.h"

namespace dlvins::bench {

struct SweepOptions {
  std::filesystem::path db;      ///< results database
  std::filesystem::path dlvins;  ///< the binary that runs (default: this one)
  int jobs = 1;                  ///< local engine: runs at once
  bool rerun_failed = false;     ///< run again the runs recorded as failed
  bool dry_run = false;          ///< list what would run, run nothing
  double progress_period_s = 10.0;  ///< a progress line at least this often while runs go on
  const std::atomic<bool>* cancel = nullptr;  ///< set (e.g. by SIGINT): stop running runs, record none of them
  /// Runs the pending runs elsewhere (the Slurm engine) and returns each index's final task state;
  /// the runs leave result files, which are then ingested (a task cancelled, preempted or lost
  /// without one stays to do). Empty: the local pool.
  std::function<std::map<std::size_t, std::string>(const std::vector<std::size_t>& indices, std::ostream& progress)>
      remote;
};

struct SweepOutcome {
  std::size_t total = 0, already = 0, ingested = 0, ran = 0, failed = 0, left = 0;
  double wall_s = 0.0;
  bool interrupted = false;
};

/// Where a sweep's run folders go: the sweep's `out`, else <db folder>/<db stem>_runs.
std::filesystem::path runsRoot(const SweepSpec& spec, const std::filesystem::path& db);

/// Checks every run (InputError naming the option, part or file) and returns their records.
std::vector<RunRecord> describeSweep(const SweepSpec& spec, const std::vector<RunSpec>& runs);

SweepOutcome runSweep(const SweepSpec& spec, const SweepOptions& options, std::ostream& progress);

/// "1h02m03s" / "4m05s" / "12s".
std::string formatDuration(double seconds);

}  // namespace dlvins::bench
