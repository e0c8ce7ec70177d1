#pragma once
/// \file
/// Runs a program with an argv (never through a shell) and captures what it prints: the engines of
/// `dlvins bench sweep` call sbatch, squeue, sacct and scancel this way, so that no path or
/// argument is ever re-parsed by a shell.

#include <string>
#include <vector>

namespace dlvins::bench {

/// What a finished command left behind.
struct CommandOutput {
  /// The program's exit status; 128 + N when signal N ended it; 127 when it could not be started.
  int exit_code = -1;
  std::string out;         ///< everything it wrote to stdout
  std::string err;         ///< everything it wrote to stderr (or why it could not be started)
  bool started = false;    ///< false when posix_spawnp failed (not found, not executable)
  bool timed_out = false;  ///< true when it ran past `timeout_s` and was killed
};

/// Runs `argv[0]` (looked up on PATH unless it holds a '/') with `argv`, stdin from /dev/null,
/// stdout and stderr captured; kills it (SIGKILL) after `timeout_s` seconds (<= 0: no limit).
/// The calling process's environment is passed on. Never throws for a failing command: look at
/// `started`, `exit_code` and `err`. An empty `argv` reads as a command that could not start.
CommandOutput captureCommand(const std::vector<std::string>& argv, double timeout_s = 60.0);

/// "prog 'arg with space' x": a display form of `argv` for messages (not for a shell to run).
std::string displayCommand(const std::vector<std::string>& argv);

}  // namespace dlvins::bench
