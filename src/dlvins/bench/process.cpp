#include "dlvins/bench/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <thread>

#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::bench {
namespace {

using Clock = std::chrono::steady_clock;

pid_t spawn(const std::vector<std::string>& argv, int out_fd) {
  if (argv.empty()) throw InputError("no program to run", {"", 0, "argv"});
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  // A pipe closed on exec tells the parent whether exec worked (errno otherwise).
  int status_pipe[2];
  if (pipe2(status_pipe, O_CLOEXEC) != 0)
    throw InputError(fmt::format("cannot start: {}", std::strerror(errno)), {argv[0], 0, "program"});
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    close(status_pipe[0]);
    close(status_pipe[1]);
    throw InputError(fmt::format("cannot start: {}", std::strerror(errno)), {argv[0], 0, "program"});
  }
  if (pid == 0) {
    // The child: only async-signal-safe calls until exec. Its own process group (a time limit
    // stops its children too), and it dies with the sweep (a killed sweep leaves no run behind
    // writing into a folder the resumed sweep reuses).
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    const int in = open("/dev/null", O_RDONLY);
    if (in >= 0) dup2(in, STDIN_FILENO);
    dup2(out_fd, STDOUT_FILENO);
    dup2(out_fd, STDERR_FILENO);
    execvp(args[0], args.data());
    const int e = errno;
    (void)!write(status_pipe[1], &e, sizeof e);
    _exit(127);
  }
  close(status_pipe[1]);
  int child_errno = 0;
  ssize_t n = 0;
  do {
    n = read(status_pipe[0], &child_errno, sizeof child_errno);
  } while (n < 0 && errno == EINTR);
  close(status_pipe[0]);
  if (n == static_cast<ssize_t>(sizeof child_errno)) {
    waitpid(pid, nullptr, 0);
    throw InputError(fmt::format("cannot start: {}", std::strerror(child_errno)), {argv[0], 0, "program"});
  }
  return pid;
}

ProcessResult wait(pid_t pid, double timeout_s, const std::atomic<bool>* cancel) {
  ProcessResult r;
  const auto t0 = Clock::now();
  Clock::time_point killed_at{};
  bool term_sent = false;
  int status = 0;
  for (auto sleep = std::chrono::milliseconds(1);; sleep = std::min(sleep * 2, std::chrono::milliseconds(50))) {
    const pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) {  // lost the child (reaped elsewhere?): not a success
      r.exit_code = -1;
      r.signal = SIGKILL;
      r.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      return r;
    }
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!term_sent && ((timeout_s > 0 && elapsed > timeout_s) || (cancel && cancel->load()))) {
      r.timed_out = !(cancel && cancel->load());
      r.cancelled = !r.timed_out;
      kill(-pid, SIGTERM);
      term_sent = true;
      killed_at = Clock::now();
    } else if (term_sent && Clock::now() - killed_at > std::chrono::seconds(5)) {
      kill(-pid, SIGKILL);
    }
    std::this_thread::sleep_for(sleep);
  }
  r.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    r.signal = WTERMSIG(status);
  }
  if (term_sent) kill(-pid, SIGKILL);  // whatever of its group is left
  return r;
}

}  // namespace

std::string ProcessResult::describe() const {
  if (timed_out) return fmt::format("timed out after {:.0f} s", wall_s);
  if (cancelled) return "stopped (the sweep was interrupted)";
  if (signal != 0) return fmt::format("killed by signal {} ({})", signal, strsignal(signal));
  return fmt::format("exit status {}", exit_code);
}

ProcessResult runProcess(const std::vector<std::string>& argv, const std::filesystem::path& log, double timeout_s,
                         const std::atomic<bool>* cancel) {
  const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(fmt::format("cannot write: {}", std::strerror(errno)), {log.string(), 0, "log"});
  pid_t pid = 0;
  try {
    pid = spawn(argv, fd);
  } catch (...) {
    close(fd);
    throw;
  }
  close(fd);
  return wait(pid, timeout_s, cancel);
}

std::filesystem::path selfExecutable() { return std::filesystem::read_symlink("/proc/self/exe"); }

}  // namespace dlvins::bench
