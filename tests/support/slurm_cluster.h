#pragma once
/// \file
/// A throw-away one-node Slurm cluster on localhost for tests: munged with its own key and socket,
/// slurmctld and slurmd in the foreground as children of the test, every file in one temporary
/// folder, SLURM_CONF pointing at its slurm.conf while it lives. Debian's slurmctld, slurmd,
/// slurm-client and munge packages (scripts/install-deps.sh).

#include <sys/types.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace dlvins::testing {

class SlurmCluster {
 public:
  /// Starts the daemons and waits (up to `timeout_s` [s]) until sinfo shows the node idle. When
  /// it cannot (a package missing, a daemon exiting, not permitted), ok() is false and whyNot()
  /// says why, with the tail of the daemons' logs; what it started is stopped again.
  explicit SlurmCluster(double timeout_s = 60.0);
  /// Stops slurmd, slurmctld and munged (SIGTERM, then SIGKILL) and removes the folder.
  ~SlurmCluster();
  SlurmCluster(const SlurmCluster&) = delete;
  SlurmCluster& operator=(const SlurmCluster&) = delete;

  bool ok() const { return why_not_.empty(); }
  const std::string& whyNot() const { return why_not_; }
  /// The cluster's folder (slurm.conf, logs, state); tests may put their files here.
  const std::filesystem::path& dir() const { return dir_; }
  /// The tail of every daemon's log, for failure messages.
  std::string logTails(std::size_t lines = 15) const;

 private:
  struct Daemon {
    std::string name;
    pid_t pid = -1;
    std::filesystem::path log;
  };
  bool start(double timeout_s);
  bool spawn(const std::string& name, const std::vector<std::string>& argv);
  std::optional<std::string> exitedDaemon();
  void stopAll();

  std::filesystem::path dir_;
  std::vector<Daemon> daemons_;
  std::string why_not_;
  std::optional<std::string> old_slurm_conf_;
};

}  // namespace dlvins::testing
