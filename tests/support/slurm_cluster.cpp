#include "support/slurm_cluster.h"

#include <fcntl.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <sstream>
#include <thread>

#include "dlvins/bench/capture_command.h"

namespace dlvins::testing {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

/// `name` on PATH or in the sbin folders (which a non-root PATH often lacks); "" when absent.
std::string findProgram(const std::string& name) {
  std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  path += ":/usr/sbin:/sbin:/usr/local/sbin";
  std::istringstream dirs(path);
  for (std::string dir; std::getline(dirs, dir, ':');) {
    if (dir.empty()) continue;
    const auto candidate = fs::path(dir) / name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return "";
}

/// A TCP port on 127.0.0.1 that nothing listens on right now (0 when none could be had).
int freePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  ::close(fd);
  return port;
}

std::string tail(const fs::path& file, std::size_t lines) {
  std::ifstream in(file);
  std::deque<std::string> last;
  for (std::string line; std::getline(in, line);) {
    last.push_back(line);
    if (last.size() > lines) last.pop_front();
  }
  std::string text;
  for (const auto& l : last) text += "    " + l + "\n";
  return text;
}

/// The node line of slurm.conf for this machine: `slurmd -C`'s (the real sockets, cores and
/// memory) under the name localhost, or one made of the CPU count and memory when that fails.
std::string nodeLine(const std::string& slurmd) {
  const auto probe = bench::captureCommand({slurmd, "-C"}, 30.0);
  std::string line = probe.out.substr(0, probe.out.find('\n'));
  if (probe.exit_code == 0 && line.rfind("NodeName=", 0) == 0) {
    const auto end = line.find(' ');
    if (end != std::string::npos) return "NodeName=localhost NodeAddr=127.0.0.1" + line.substr(end);
  }
  const long cpus = std::max(1L, ::sysconf(_SC_NPROCESSORS_ONLN));
  const long mem_mb = ::sysconf(_SC_PHYS_PAGES) / 1024 * ::sysconf(_SC_PAGESIZE) / 1024;
  return "NodeName=localhost NodeAddr=127.0.0.1 CPUs=" + std::to_string(cpus) +
         " RealMemory=" + std::to_string(std::max(1L, mem_mb));
}

}  // namespace

SlurmCluster::SlurmCluster(double timeout_s) {
  if (const char* old = std::getenv("SLURM_CONF")) old_slurm_conf_ = old;
  // A short folder: Unix sockets (munge's, slurmd's) allow ~100 characters of path.
  std::string pattern = "/tmp/dlvins-slurm-XXXXXX";
  if (::mkdtemp(pattern.data()) == nullptr) {
    why_not_ = "cannot create a temporary folder under /tmp";
    return;
  }
  dir_ = pattern;
  if (!start(timeout_s)) {
    why_not_ += '\n';
    why_not_ += logTails();
    stopAll();
  }
}

SlurmCluster::~SlurmCluster() {
  stopAll();
  if (old_slurm_conf_)
    ::setenv("SLURM_CONF", old_slurm_conf_->c_str(), 1);
  else
    ::unsetenv("SLURM_CONF");
  std::error_code ec;
  if (!dir_.empty()) fs::remove_all(dir_, ec);
}

bool SlurmCluster::start(double timeout_s) {
  const std::string munged = findProgram("munged"), slurmctld = findProgram("slurmctld"),
                    slurmd = findProgram("slurmd"), sinfo = findProgram("sinfo");
  for (const auto& [name, path] : {std::pair{"munged", munged},
                                   {"slurmctld", slurmctld},
                                   {"slurmd", slurmd},
                                   {"sinfo", sinfo},
                                   {"sbatch", findProgram("sbatch")}}) {
    if (path.empty()) {
      why_not_ =
          std::string(name) + " not found: install slurmctld slurmd slurm-client munge (scripts/install-deps.sh)";
      return false;
    }
  }
  const passwd* user = ::getpwuid(::getuid());
  if (!user) {
    why_not_ = "the current user has no name";
    return false;
  }
  for (const char* sub : {"munge", "state", "spool", "log"}) fs::create_directories(dir_ / sub);
  ::chmod((dir_ / "munge").c_str(), 0700);

  // munge: a key of its own (1 KiB from /dev/urandom), socket, pid, seed and log in the folder.
  const auto key = dir_ / "munge" / "munge.key";
  {
    std::ifstream random("/dev/urandom", std::ios::binary);
    std::string bytes(1024, '\0');
    random.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    std::ofstream(key, std::ios::binary) << bytes;
    ::chmod(key.c_str(), 0400);
  }
  const auto socket = dir_ / "munge" / "munge.socket";
  if (!spawn("munged", {munged, "--foreground", "--force", "--key-file=" + key.string(), "--socket=" + socket.string(),
                        "--pid-file=" + (dir_ / "munge" / "munged.pid").string(),
                        "--log-file=" + (dir_ / "log" / "munged.log").string(),
                        "--seed-file=" + (dir_ / "munge" / "munged.seed").string()}))
    return false;

  const int ctld_port = freePort(), slurmd_port = freePort();
  if (ctld_port == 0 || slurmd_port == 0 || ctld_port == slurmd_port) {
    why_not_ = "no free TCP ports on 127.0.0.1";
    return false;
  }
  const auto conf = dir_ / "slurm.conf";
  const std::string d = dir_.string();
  std::ofstream(conf) << "# A throw-away one-node cluster of dlvins' tests (tests/support/slurm_cluster.cpp).\n"
                      << "ClusterName=dlvinstest\n"
                      << "SlurmctldHost=localhost(127.0.0.1)\n"
                      << "SlurmctldPort=" << ctld_port << "\nSlurmdPort=" << slurmd_port << "\n"
                      << "SlurmUser=" << user->pw_name << "\nSlurmdUser=" << user->pw_name << "\n"
                      << "AuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket=" << socket.string() << "\n"
                      << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
                      << "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n"
                      << "SchedulerType=sched/builtin\nSelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n"
                      << "MpiDefault=none\nMailProg=/bin/true\nReturnToService=2\n"
                      << "StateSaveLocation=" << d << "/state\nSlurmdSpoolDir=" << d << "/spool\n"
                      << "SlurmctldPidFile=" << d << "/slurmctld.pid\nSlurmdPidFile=" << d << "/slurmd.pid\n"
                      << "SlurmctldLogFile=" << d << "/log/slurmctld.log\nSlurmdLogFile=" << d << "/log/slurmd.log\n"
                      << nodeLine(slurmd) << " State=UNKNOWN\n"
                      << "PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP\n";
  ::setenv("SLURM_CONF", conf.c_str(), 1);

  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (!fs::exists(socket)) {
    if (auto dead = exitedDaemon()) return false;
    if (Clock::now() > deadline) {
      why_not_ = "munged did not create its socket";
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (!spawn("slurmctld", {slurmctld, "-D", "-i"}) || !spawn("slurmd", {slurmd, "-D", "-N", "localhost"})) return false;

  std::string last_state;
  for (;;) {
    if (exitedDaemon()) return false;
    const auto out = bench::captureCommand({sinfo, "-h", "-N", "-n", "localhost", "-o", "%T"}, 20.0);
    last_state = out.exit_code == 0 ? out.out : out.err;
    if (out.exit_code == 0 && out.out.rfind("idle", 0) == 0) return true;
    if (Clock::now() > deadline) {
      why_not_ = "the node did not become idle in " + std::to_string(static_cast<int>(timeout_s)) +
                 " s; sinfo says: " + last_state;
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
}

bool SlurmCluster::spawn(const std::string& name, const std::vector<std::string>& argv) {
  Daemon daemon{name, -1, dir_ / "log" / (name + ".out")};
  // Everything the child needs is made before fork: it only calls async-signal-safe functions.
  std::vector<char*> cargv;
  for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  const int out = ::open(daemon.log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  const int null = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    // The daemons end with the test, even when ctest kills it.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(126);
    ::dup2(null, 0);
    ::dup2(out, 1);
    ::dup2(out, 2);
    ::execv(cargv[0], cargv.data());
    ::_exit(127);
  }
  ::close(out);
  ::close(null);
  if (pid < 0) {
    why_not_ = "cannot fork " + name;
    return false;
  }
  daemon.pid = pid;
  daemons_.push_back(daemon);
  return true;
}

std::optional<std::string> SlurmCluster::exitedDaemon() {
  for (auto& d : daemons_) {
    int status = 0;
    if (d.pid > 0 && ::waitpid(d.pid, &status, WNOHANG) == d.pid) {
      d.pid = -1;
      why_not_ = d.name + " exited (" +
                 (WIFEXITED(status) ? "status " + std::to_string(WEXITSTATUS(status))
                                    : "signal " + std::to_string(WTERMSIG(status))) +
                 ")";
      return d.name;
    }
  }
  return std::nullopt;
}

void SlurmCluster::stopAll() {
  for (auto it = daemons_.rbegin(); it != daemons_.rend(); ++it) {
    if (it->pid <= 0) continue;
    ::kill(it->pid, SIGTERM);
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    int status = 0;
    while (::waitpid(it->pid, &status, WNOHANG) == 0) {
      if (Clock::now() > deadline) {
        ::kill(it->pid, SIGKILL);
        ::waitpid(it->pid, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    it->pid = -1;
  }
}

std::string SlurmCluster::logTails(std::size_t lines) const {
  std::string text;
  for (const auto& d : daemons_) {
    text += "  " + d.name + " (" + d.log.string() + "):\n" + tail(d.log, lines);
  }
  if (daemons_.empty()) text += "  (no daemon was started)\n";
  return text;
}

}  // namespace dlvins::testing
