#pragma once
/// \file
/// The Slurm engine of `dlvins bench sweep`: the runs still to do become ONE array job
/// (`sbatch --array=3,5,7`), each array task runs the sweep's task command for its index, and the
/// engine follows the job with squeue (and sacct for the final states) until no task is left.
/// Tasks write result files; the sweep driver ingests them (tasks never write the database).

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::bench {

/// How the sweep talks to Slurm (`slurm.*` options; see describeOptions for ranges).
struct SlurmOptions {
  std::string sbatch = "sbatch";         ///< the sbatch command (a name on PATH or a path)
  std::string squeue = "squeue";         ///< the squeue command
  std::string sacct = "sacct";           ///< the sacct command
  std::string scancel = "scancel";       ///< the scancel command
  std::vector<std::string> sbatch_args;  ///< extra sbatch arguments (e.g. --partition=debug), from --slurm-arg
  int max_parallel = 0;                  ///< array throttle (%N): at most this many tasks at once, 0 = none
  double poll_s = 2.0;                   ///< squeue polling period [s]
  double task_time_limit_s = 0;    ///< sbatch --time per task [s] (rounded up to minutes), 0 = the partition's default
  std::filesystem::path work_dir;  ///< job script and per-task logs (task_<index>.log) go here
  std::string job_name = "dlvins-sweep";  ///< sbatch --job-name
};

/// One array task as sacct (or, with accounting off, squeue) last saw it.
struct SlurmTaskState {
  std::size_t index;  ///< the sweep's run index (= SLURM_ARRAY_TASK_ID)
  /// Slurm's state name (PENDING, RUNNING, COMPLETED, FAILED, CANCELLED, TIMEOUT, ...); UNKNOWN when the task left
  /// the queue before squeue saw how it ended and sacct could not tell.
  std::string state;
  int exit_code = -1;  ///< the task's exit status (128 + N for signal N), -1 while unknown
};

/// What the engine knows about the array job; passed to the progress callback.
struct SlurmProgress {
  std::string job_id;                                             ///< Slurm's job id of the array
  std::size_t pending = 0, running = 0, finished = 0, total = 0;  ///< task counts
  std::vector<SlurmTaskState> tasks;                              ///< one per index, ascending
  /// Where the final states came from when not from sacct (accounting off, sacct failing), else "".
  std::string note;
};

/// Submits ONE `sbatch --array=<indices>` job (indices may be sparse, e.g. 3,5,7, when resuming) whose task runs
/// `task_argv` followed by `--index $SLURM_ARRAY_TASK_ID`; polls squeue until no task is left, calling
/// `on_progress` when the counts change (and once more with the final states); then asks sacct for the final
/// states (when accounting is off, reports what squeue last saw and says so in SlurmProgress::note and the log).
/// Returns the final state per index, ascending. InputError with the command's stderr when sbatch is missing or
/// refuses the job, or when `options` are out of range. A SIGINT or SIGTERM while waiting scancels the job, then
/// the previous disposition of that signal applies (re-raised: by default the program ends); when the caller's
/// own handler returns, the engine waits for the cancelled tasks and returns their states (a signal the program
/// ignores stays ignored). The job script is `<work_dir>/<job_name>.sbatch.sh`. Not for two threads at once (one
/// signal flag). Empty `indices`: returns {} without calling Slurm.
std::vector<SlurmTaskState> runSlurmArray(const std::vector<std::size_t>& indices,
                                          const std::vector<std::string>& task_argv, const SlurmOptions& options,
                                          const std::function<void(const SlurmProgress&)>& on_progress);

/// True when `sbatch --version` runs.
bool slurmAvailable(const SlurmOptions& options);

/// The options and their ranges (`sbatch_args` and `work_dir` come from the command line and the sweep).
void describeOptions(config::OptionScope& s, SlurmOptions& o);

}  // namespace dlvins::bench
