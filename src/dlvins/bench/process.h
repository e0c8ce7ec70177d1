#pragma once
/// \file
/// Running a child process with a time limit, its output into a log file, for sweep runs (short
/// queries whose output is read: capture_command.h).

#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

namespace dlvins::bench {

struct ProcessResult {
  int exit_code = -1;     ///< the child's exit status; -1 when it was killed by a signal
  int signal = 0;         ///< the signal that ended it (0 = it exited)
  bool timed_out = false; ///< it ran past the limit and was killed
  bool cancelled = false; ///< `cancel` was set while it ran and it was stopped
  double wall_s = 0.0;
  /// "exit status 3", "killed by signal 11 (Segmentation fault)", "timed out after 60 s", ...
  std::string describe() const;
  bool ok() const { return exit_code == 0 && signal == 0 && !timed_out && !cancelled; }
};

/// Runs `argv` (argv[0] the program: an absolute path, or a name looked up in PATH) with stdout
/// and stderr appended to `log`, in its own process group. Past `timeout_s` (<= 0: none) or when
/// `cancel` becomes true the group gets SIGTERM, then SIGKILL 5 s later. The child gets SIGKILL
/// when the calling thread dies (PR_SET_PDEATHSIG): a killed sweep leaves no run behind. InputError
/// when the program cannot be started or the log not written.
ProcessResult runProcess(const std::vector<std::string>& argv, const std::filesystem::path& log, double timeout_s,
                         const std::atomic<bool>* cancel = nullptr);

/// The path of the running executable (/proc/self/exe).
std::filesystem::path selfExecutable();

}  // namespace dlvins::bench
