#include "dlvins/bench/slurm_engine.h"

#include <signal.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <map>
#include <stdexcept>
#include <system_error>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "dlvins/bench/capture_command.h"
#include "dlvins/bench/slurm_job.h"
#include "dlvins/config/option_registry.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"

namespace dlvins::bench {
namespace {

using Clock = std::chrono::steady_clock;

/// How long one squeue/sacct/scancel may take before it is killed [s] (Slurm's own RPC timeout is 10 s).
constexpr double kQueryTimeoutS = 60.0;
/// squeue failing for this long in a row ends the wait with an error [s].
constexpr double kGiveUpAfterS = 300.0;

// The signal handler's only state: which signal arrived (0: none). A handler can touch nothing else.
volatile sig_atomic_t g_signal = 0;
extern "C" void onSignal(int signal) { g_signal = signal; }

/// Catches SIGINT and SIGTERM while it lives; restores the previous handlers on destruction.
class SignalGuard {
 public:
  SignalGuard() {
    g_signal = 0;
    struct sigaction action {};
    action.sa_handler = onSignal;
    sigemptyset(&action.sa_mask);
    // A signal the program ignores (nohup, a background job) stays ignored: it cancels nothing.
    sigaction(SIGINT, nullptr, &old_int_);
    sigaction(SIGTERM, nullptr, &old_term_);
    if (old_int_.sa_handler != SIG_IGN) sigaction(SIGINT, &action, nullptr);
    if (old_term_.sa_handler != SIG_IGN) sigaction(SIGTERM, &action, nullptr);
  }
  ~SignalGuard() { restore(); }
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;

  /// Puts the previous handlers back and sends `signal` to this process, so that it reaches them.
  void restoreAndRaise(int signal) {
    restore();
    ::raise(signal);
  }

 private:
  void restore() {
    if (restored_) return;
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
    restored_ = true;
  }
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
  bool restored_ = false;
};

std::string trimmed(std::string text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.pop_back();
  return text;
}

/// The tasks of one array job as the engine knows them, by index.
class TaskTable {
 public:
  explicit TaskTable(const std::vector<std::size_t>& indices) {
    for (std::size_t i : indices) tasks_[i] = {i, "PENDING", -1};
  }

  /// Takes squeue's view; tasks it no longer lists have left the queue: finished.
  void updateFromSqueue(const std::vector<SlurmTaskState>& listed) {
    std::map<std::size_t, const SlurmTaskState*> seen;
    for (const auto& t : listed)
      if (tasks_.count(t.index)) seen[t.index] = &t;
    for (auto& [index, task] : tasks_) {
      if (const auto it = seen.find(index); it != seen.end()) {
        task.state = it->second->state;
        task.exit_code = it->second->exit_code;
      } else if (!isFinalSlurmState(task.state)) {
        task.state = "UNKNOWN";  // purged from the controller's memory before squeue saw its end
      }
    }
  }
  /// Final states from sacct win over squeue's, unless sacct lags behind (still not final there).
  void updateFromSacct(const std::vector<SlurmTaskState>& listed) {
    for (const auto& t : listed) {
      const auto it = tasks_.find(t.index);
      if (it != tasks_.end() && (isFinalSlurmState(t.state) || !isFinalSlurmState(it->second.state))) it->second = t;
    }
  }
  /// True when no task can change any more.
  bool allFinal() const {
    return std::all_of(tasks_.begin(), tasks_.end(), [](const auto& kv) { return isFinalSlurmState(kv.second.state); });
  }

  SlurmProgress progress(const std::string& job_id) const {
    SlurmProgress p;
    p.job_id = job_id;
    p.total = tasks_.size();
    for (const auto& [index, task] : tasks_) {
      p.tasks.push_back(task);
      if (isFinalSlurmState(task.state))
        ++p.finished;
      else if (task.state == "PENDING" || task.state == "REQUEUED" || task.state == "REQUEUE_HOLD" ||
               task.state == "REQUEUE_FED")
        ++p.pending;
      else
        ++p.running;
    }
    return p;
  }

 private:
  std::map<std::size_t, SlurmTaskState> tasks_;
};

/// Follows one array job with squeue until none of its tasks is left.
class ArrayJobWatcher {
 public:
  ArrayJobWatcher(const SlurmOptions& options, std::string job_id, TaskTable& table,
                  const std::function<void(const SlurmProgress&)>& on_progress)
      : options_(options), job_id_(std::move(job_id)), table_(table), on_progress_(on_progress) {}

  void run() {
    SignalGuard guard;
    bool cancelled = false;
    auto last_ok = Clock::now();
    for (;;) {
      if (const int signal = g_signal; signal != 0 && !cancelled) {
        cancelled = true;
        cancel(signal);
        guard.restoreAndRaise(signal);  // by default this ends the program here
        g_signal = 0;                   // the caller's handler returned: wait for the cancelled tasks
      }
      if (poll()) {
        last_ok = Clock::now();
        report();
        if (table_.allFinal()) return;
      } else if (std::chrono::duration<double>(Clock::now() - last_ok).count() > kGiveUpAfterS) {
        throw std::runtime_error("squeue has failed for " + std::to_string(static_cast<int>(kGiveUpAfterS)) +
                                 " s while following Slurm job " + job_id_ + ": " + last_error_ +
                                 " (the job may still run: squeue -j " + job_id_ + ")");
      }
      sleepOrSignal();
    }
  }

 private:
  /// One squeue query; false when squeue failed (a busy or restarting controller: tried again).
  bool poll() {
    const std::vector<std::string> fields = with_exit_code_
                                                ? std::vector<std::string>{"-O", "ArrayTaskID:32,State:32,exit_code:16"}
                                                : std::vector<std::string>{"-o", "%K %T"};
    std::vector<std::string> argv = {options_.squeue, "-h", "-r", "-t", "all", "-j", job_id_};
    argv.insert(argv.end(), fields.begin(), fields.end());
    const auto out = captureCommand(argv, kQueryTimeoutS);
    if (out.exit_code == 0) {
      table_.updateFromSqueue(parseSqueueTasks(out.out, with_exit_code_));
      return true;
    }
    if (out.err.find("Invalid job id") != std::string::npos) {  // purged: every task has ended
      table_.updateFromSqueue({});
      return true;
    }
    if (with_exit_code_ && out.err.find("exit_code") != std::string::npos) {
      with_exit_code_ = false;  // an older squeue without that field
      return poll();
    }
    last_error_ = trimmed(out.err);
    spdlog::debug("slurm: {} failed: {}", displayCommand(argv), last_error_);
    return false;
  }

  void report() {
    auto p = table_.progress(job_id_);
    const bool changed =
        p.pending != last_.pending || p.running != last_.running || p.finished != last_.finished || !reported_;
    if (changed && on_progress_) on_progress_(p);
    reported_ = true;
    last_ = std::move(p);
  }

  void cancel(int signal) {
    spdlog::warn("slurm: signal {} while waiting: cancelling job {}", signal, job_id_);
    const auto out = captureCommand({options_.scancel, job_id_}, kQueryTimeoutS);
    if (out.exit_code != 0) spdlog::error("slurm: scancel {} failed: {}", job_id_, trimmed(out.err));
  }

  void sleepOrSignal() const {
    const auto until = Clock::now() + std::chrono::duration<double>(options_.poll_s);
    while (Clock::now() < until && g_signal == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }

  const SlurmOptions& options_;
  std::string job_id_;
  TaskTable& table_;
  const std::function<void(const SlurmProgress&)>& on_progress_;
  bool with_exit_code_ = true;
  bool reported_ = false;
  SlurmProgress last_;
  std::string last_error_;
};

/// Asks sacct for the final states; "" when it answered, else why not (accounting off, ...).
std::string finalStatesFromSacct(const SlurmOptions& options, const std::string& job_id, TaskTable& table) {
  const auto out =
      captureCommand({options.sacct, "-n", "-P", "-X", "-j", job_id, "-o", "JobID,State,ExitCode"}, kQueryTimeoutS);
  if (out.exit_code != 0) return trimmed(out.err.empty() ? out.out : out.err);
  const auto tasks = parseSacctTasks(out.out, job_id);
  if (tasks.empty()) return "sacct knows no task of job " + job_id;
  table.updateFromSacct(tasks);
  return "";
}

}  // namespace

void describeOptions(config::OptionScope& s, SlurmOptions& o) {
  s.add("sbatch", o.sbatch, "the sbatch command (a name on PATH or a path)");
  s.add("squeue", o.squeue, "the squeue command");
  s.add("sacct", o.sacct, "the sacct command (final states; with accounting off, squeue's last view is kept)");
  s.add("scancel", o.scancel, "the scancel command (run on SIGINT/SIGTERM while waiting)");
  s.internal("sbatch_args", "--slurm-arg on the command line");
  s.add("max_parallel", o.max_parallel, "at most this many array tasks at once (sbatch --array=...%N), 0: no limit")
      .atLeast(0);
  s.add("poll_s", o.poll_s, "squeue polling period [s]").atLeast(0.05);
  s.add("task_time_limit_s", o.task_time_limit_s,
        "sbatch --time per task [s], rounded up to minutes; 0: the partition's default")
      .atLeast(0.0);
  s.internal("work_dir", "the sweep's output folder");
  s.add("job_name", o.job_name, "sbatch --job-name");
  s.check("job_name", [&o] {
    return o.job_name.empty() || o.job_name.find_first_of("\n\r") != std::string::npos ? "must be one non-empty line"
                                                                                       : "";
  });
  const std::pair<const char*, const std::string*> commands[] = {
      {"sbatch", &o.sbatch}, {"squeue", &o.squeue}, {"sacct", &o.sacct}, {"scancel", &o.scancel}};
  for (const auto& [key, command] : commands)
    s.check(key, [command] { return command->empty() ? "must name a command" : ""; });
}

bool slurmAvailable(const SlurmOptions& options) {
  return captureCommand({options.sbatch, "--version"}, 30.0).exit_code == 0;
}

std::vector<SlurmTaskState> runSlurmArray(const std::vector<std::size_t>& indices_in,
                                          const std::vector<std::string>& task_argv, const SlurmOptions& options_in,
                                          const std::function<void(const SlurmProgress&)>& on_progress) {
  config::validateOptions("slurm", options_in);
  if (indices_in.empty()) return {};
  if (task_argv.empty()) throw InputError("the Slurm task command is empty");
  std::vector<std::size_t> indices = indices_in;
  std::sort(indices.begin(), indices.end());
  indices.erase(std::unique(indices.begin(), indices.end()), indices.end());

  SlurmOptions options = options_in;
  if (options.work_dir.empty()) throw InputError("the Slurm engine needs a work folder", {"", 0, "work_dir"});
  options.work_dir = std::filesystem::absolute(options.work_dir).lexically_normal();
  if (!options.work_dir.has_filename()) options.work_dir = options.work_dir.parent_path();
  std::error_code ec;
  std::filesystem::create_directories(options.work_dir, ec);
  if (ec)
    throw InputError("cannot create the Slurm work folder: " + ec.message(),
                     {options.work_dir.string(), 0, "work_dir"});

  std::string file_name = options.job_name;  // the job name in a file name: no folders, no odd characters
  for (char& c : file_name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  const auto script = options.work_dir / (file_name + ".sbatch.sh");
  writeFileAtomically(script, slurmJobScript(task_argv));
  std::filesystem::permissions(script, std::filesystem::perms::owner_all | std::filesystem::perms::group_read |
                                           std::filesystem::perms::group_exec | std::filesystem::perms::others_read |
                                           std::filesystem::perms::others_exec);

  const auto argv = sbatchArgv(options, indices, script);
  const auto submitted = captureCommand(argv, kQueryTimeoutS);
  if (!submitted.started)
    throw InputError("Slurm's sbatch cannot be run (is Slurm installed? see slurm.sbatch): " + submitted.err,
                     {"", 0, "slurm.sbatch"});
  const auto job_id = parseSbatchJobId(submitted.out);
  if (submitted.exit_code != 0 || !job_id)
    throw InputError(fmt::format("sbatch refused the array job (exit {}): {}", submitted.exit_code,
                                 trimmed(submitted.err.empty() ? submitted.out : submitted.err)),
                     {script.string(), 0, displayCommand(argv)});
  spdlog::info("slurm: submitted job {} ({} tasks, --array={}), logs in {}", *job_id, indices.size(),
               slurmArraySpec(indices, options.max_parallel), options.work_dir.string());

  TaskTable table(indices);
  ArrayJobWatcher(options, *job_id, table, on_progress).run();

  auto progress = table.progress(*job_id);
  if (const auto why_not = finalStatesFromSacct(options, *job_id, table); !why_not.empty()) {
    progress.note = "final states are squeue's last view (sacct: " + why_not + ")";
    spdlog::warn("slurm: job {}: {}", *job_id, progress.note);
  } else {
    progress = table.progress(*job_id);
  }
  if (on_progress) on_progress(progress);
  return progress.tasks;
}

}  // namespace dlvins::bench
