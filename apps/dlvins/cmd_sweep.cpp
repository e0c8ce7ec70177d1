// dlvins bench sweep | sweep-task | report
#include <csignal>
#include <fstream>
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/bench/process.h"
#include "dlvins/bench/report.h"
#include "dlvins/bench/sweep_runner.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"

namespace dlvins::app {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void onStop(int) { g_stop.store(true); }

struct SweepArgs {
  std::string config, db, engine = "local", dlvins;
  int jobs = 1;
  bool rerun_failed = false, dry_run = false;
  std::vector<std::string> slurm_args;
  int slurm_max_parallel = 0;
};

struct TaskArgs {
  std::string config, db;
  std::size_t index = 0;
};

struct ReportArgs {
  std::string db, out;
  bench::ReportOptions options;
};

void runSweepCommand(const SweepArgs& a) {
  const bench::SweepSpec spec = bench::readSweep(a.config);
  if (a.jobs < 1) throw InputError("must be at least 1", {"", 0, "--jobs"});
  if (a.engine != "local" && a.engine != "slurm") throw InputError("must be local or slurm", {"", 0, "--engine"});
  bench::SweepOptions o;
  o.db = a.db;
  o.dlvins = a.dlvins;
  o.jobs = a.jobs;
  o.rerun_failed = a.rerun_failed;
  o.dry_run = a.dry_run;
  o.cancel = &g_stop;
  if (a.engine == "slurm") throw InputError("the Slurm engine is not built into this dlvins yet", {"", 0, "--engine"});
  // Ctrl-C / SIGTERM: running runs are stopped and not recorded; what finished stays; the same
  // command resumes.
  std::signal(SIGINT, onStop);
  std::signal(SIGTERM, onStop);
  const bench::SweepOutcome r = bench::runSweep(spec, o, std::cerr);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (a.dry_run) return;
  fmt::print("sweep '{}': {} runs; {} already in {}, {} ingested, {} ran ({} failed) in {}{}\n", spec.name, r.total,
             r.already, a.db, r.ingested, r.ran, r.failed, bench::formatDuration(r.wall_s),
             r.interrupted ? fmt::format("; interrupted with {} runs left: run the same command to resume", r.left)
                           : "");
  if (r.interrupted) throw ExitStatus{130};
}

void runTaskCommand(const TaskArgs& a) {
  const bench::SweepSpec spec = bench::readSweep(a.config);
  const std::vector<bench::RunSpec> runs = bench::expandSweep(spec);
  if (a.index >= runs.size())
    throw InputError(fmt::format("the sweep has {} runs (indices 0..{})", runs.size(), runs.size() - 1),
                     {"", 0, "--index"});
  std::signal(SIGTERM, onStop);
  const bench::RunRecord r =
      bench::executeRun(spec, runs[a.index], bench::runsRoot(spec, a.db), bench::selfExecutable(), &g_stop);
  fmt::print("run {}: {} {} {} repeat {}: {}\n", a.index, r.dataset, r.mode, r.label, r.repeat,
             r.failed ? "FAILED: " + r.failure_reason : fmt::format("ATE {:.4f} m, {:.1f} frames/s", r.ate_odom_m, r.fps));
  if (r.failed) throw ExitStatus{3};
}

void runReportCommand(const ReportArgs& a) {
  const bench::ResultStore store = bench::ResultStore::openForReading(a.db);
  const std::vector<bench::RunRecord> rows = store.all();
  if (rows.empty()) throw InputError("no runs in the database", {a.db, 0, "--db"});
  const std::string text = bench::renderReport(rows, a.options);
  if (a.out.empty())
    fmt::print("{}", text);
  else
    writeFileAtomically(a.out, text);
}

}  // namespace

void registerBenchSweep(CLI::App& bench) {
  auto s = std::make_shared<SweepArgs>();
  CLI::App* sweep = bench.add_subcommand(
      "sweep",
      "Run a sweep file (datasets x front-ends x modes x loop closers x axes x repeats): each run a `dlvins run` "
      "(its own process, time limit) + ATE / RPE, one row per run in an SQLite database. Runs already in the "
      "database are skipped, so an interrupted sweep resumes and a second sweep adds rows. Everything is "
      "checked before the first run starts. See docs/benchmarks.md for the sweep file.");
  sweep->add_option("--config", s->config, "the sweep file (YAML)")->required();
  sweep->add_option("--db", s->db, "results database (SQLite; created when missing)")->required();
  sweep->add_option("--jobs", s->jobs, "local engine: runs at once (each run uses up to 2 threads)")->capture_default_str();
  sweep->add_option("--engine", s->engine, "local (a process pool) or slurm (one sbatch --array job)")
      ->capture_default_str();
  sweep->add_option("--dlvins", s->dlvins, "the dlvins binary that runs (default: this one)");
  sweep->add_flag("--rerun-failed", s->rerun_failed, "run again the runs recorded as failed");
  sweep->add_flag("--dry-run", s->dry_run, "check the sweep and list the runs still to do; run nothing");
  sweep->add_option("--slurm-arg", s->slurm_args, "slurm engine: an extra sbatch argument (repeatable)");
  sweep->add_option("--slurm-max-parallel", s->slurm_max_parallel, "slurm engine: array throttle (%N), 0 = none");
  sweep->callback([s] { runSweepCommand(*s); });

  auto t = std::make_shared<TaskArgs>();
  CLI::App* task = bench.add_subcommand(
      "sweep-task", "Run one run of a sweep (by index) and write its result.json: what a Slurm array task runs");
  task->add_option("--config", t->config, "the sweep file")->required();
  task->add_option("--db", t->db, "the sweep's database (locates the run folders; not written)")->required();
  task->add_option("--index", t->index, "run index (0-based, in `dlvins bench sweep --dry-run`'s order)")->required();
  task->callback([t] { runTaskCommand(*t); });

  auto r = std::make_shared<ReportArgs>();
  CLI::App* report = bench.add_subcommand(
      "report",
      "Tables from a sweep's database: ATE per sequence x configuration (stereo and mono, odometry and "
      "loop-closed; mean ± std over repeats, × = failed, best bold, second underlined, medians per dataset "
      "group), axes (ablation), runtime per stage, frames/s per machine, failed runs.");
  report->add_option("--db", r->db, "results database")->required();
  report->add_option("--format", r->options.format, "markdown | latex | csv")->capture_default_str();
  report->add_option("--unit", r->options.unit, "ATE unit: m | cm | mm")->capture_default_str();
  report->add_option("--precision", r->options.precision, "decimals (default: 3 for m, 2 for cm, 1 for mm)");
  report->add_flag("--standalone", r->options.standalone, "latex: a whole document that compiles alone");
  report->add_option("--out", r->out, "write here (default: standard output)");
  report->callback([r] { runReportCommand(*r); });
}

}  // namespace dlvins::app
