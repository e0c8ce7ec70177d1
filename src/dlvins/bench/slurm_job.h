#pragma once
/// \file
/// The pieces of a Slurm array job that need no cluster: the array specification, the job script,
/// sbatch's argv, and the parsing of sbatch, squeue and sacct output. runSlurmArray (slurm_engine.h)
/// puts them together; tests check them on their own.

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dlvins/bench/slurm_engine.h"

namespace dlvins::bench {

/// "1-3,5,7-9%2": `indices` (any order, duplicates allowed, not empty) as sbatch's --array value,
/// consecutive runs as ranges, with the throttle "%N" when `max_parallel` > 0.
std::string slurmArraySpec(std::vector<std::size_t> indices, int max_parallel);

/// The indices an --array value (or squeue/sacct's "[1-3,5%2]" / "7" task field) names; nullopt
/// when it is not one.
std::optional<std::vector<std::size_t>> parseSlurmArraySpec(const std::string& spec);

/// `text` as one POSIX shell word: single-quoted, each ' written as '\''.
std::string shellQuote(const std::string& text);

/// The job script: `#!/bin/sh`, then `exec` of `task_argv` (each word quoted) followed by
/// `--index "$SLURM_ARRAY_TASK_ID"`; it fails with a message when not run as an array task.
std::string slurmJobScript(const std::vector<std::string>& task_argv);

/// sbatch's full argv: --parsable, --job-name, --array, --output=<work_dir>/task_%a.log, --time
/// when set, then `options.sbatch_args`, then `script`. `work_dir` must be absolute; '%' in it is
/// escaped for Slurm's file name patterns.
std::vector<std::string> sbatchArgv(const SlurmOptions& options, const std::vector<std::size_t>& indices,
                                    const std::filesystem::path& script);

/// sbatch's --time value for `seconds` (> 0), rounded up to whole minutes: "D-HH:MM:00".
std::string slurmTimeLimit(double seconds);

/// The job id of `sbatch --parsable`'s output ("123" or "123;cluster"); nullopt when it is none.
std::optional<std::string> parseSbatchJobId(const std::string& out);

/// True for a state a task does not leave (COMPLETED, FAILED, CANCELLED, TIMEOUT, NODE_FAIL, ...).
bool isFinalSlurmState(const std::string& state);

/// One task per line of `squeue -h -r -t all -j ID -O ArrayTaskID,State,exit_code` (or of
/// `-o "%K %T"` when `with_exit_code` is false; exit codes are raw wait statuses). Lines it does
/// not understand are skipped.
std::vector<SlurmTaskState> parseSqueueTasks(const std::string& out, bool with_exit_code);

/// One task per line of `sacct -n -P -X -j ID -o JobID,State,ExitCode` ("12_3|FAILED|1:0").
std::vector<SlurmTaskState> parseSacctTasks(const std::string& out, const std::string& job_id);

}  // namespace dlvins::bench
