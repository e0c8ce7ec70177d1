// dlvins bench sweep | sweep-task | report
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/bench/process.h"
#include "dlvins/bench/report.h"
#include "dlvins/bench/slurm_engine.h"
#include "dlvins/bench/sweep_plots.h"
#include "dlvins/bench/sweep_runner.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"

namespace dlvins::app {
namespace {


/// Overrides of the sweep file's lists from the command line (a quick first pass; the same
/// overrides go to every cluster task, so that run indices agree).
struct Overrides {
  std::vector<std::string> frontends, modes, loops;
  int repeats = 0;
  void add(CLI::App& cmd) {
    cmd.add_option("--frontends", frontends, "only these front-ends (instead of the file's)")->delimiter(',');
    cmd.add_option("--modes", modes, "only these modes")->delimiter(',');
    cmd.add_option("--loops", loops, "only these loop closers")->delimiter(',');
    cmd.add_option("--repeats", repeats, "this many repeats (instead of the file's)");
  }
  void apply(bench::SweepSpec& s) const {
    for (const auto* list : {&frontends, &modes, &loops}) {
      std::set<std::string> seen;
      for (const auto& v : *list)
        if (!seen.insert(v).second) throw InputError(fmt::format("'{}' is listed twice", v), {"", 0, "--frontends"});
    }
    for (const auto& f : frontends)
      if (f.find('_') == std::string::npos)
        throw InputError(fmt::format("'{}' is not <extractor>_<tracker>", f), {"", 0, "--frontends"});
    if (!frontends.empty()) s.frontends = frontends;
    if (!modes.empty()) s.modes = modes;
    if (!loops.empty()) s.loops = loops;
    if (repeats < 0 || repeats > 1000) throw InputError("must be in [1, 1000]", {"", 0, "--repeats"});
    if (repeats > 0) s.repeats = repeats;
    for (const auto& m : s.modes)
      if (m != "mono" && m != "stereo") throw InputError(fmt::format("'{}': a mode is mono or stereo", m), {"", 0, "--modes"});
  }
  void forward(std::vector<std::string>& argv) const {
    const auto list = [&argv](const char* flag, const std::vector<std::string>& v) {
      if (v.empty()) return;
      std::string joined;
      for (const auto& x : v) joined += (joined.empty() ? "" : ",") + x;
      argv.insert(argv.end(), {flag, joined});
    };
    list("--frontends", frontends);
    list("--modes", modes);
    list("--loops", loops);
    if (repeats > 0) argv.insert(argv.end(), {"--repeats", std::to_string(repeats)});
  }
};

struct SweepArgs {
  Overrides overrides;
  std::string config, db, engine = "local", dlvins;
  std::vector<std::string> add_datasets;
  int jobs = 1;
  bool rerun_failed = false, dry_run = false;
  std::vector<std::string> slurm_args;
  int slurm_max_parallel = 0;
};

struct TaskArgs {
  Overrides overrides;
  std::string config, db;
  std::vector<std::string> add_datasets;
  std::size_t index = 0;
};

struct PlotArgs {
  std::string db, out, formats = "png,pdf";
  bench::PlotOptions options;
};

struct ReportArgs {
  std::string db, out;
  bench::ReportOptions options;
};

void runSweepCommand(const SweepArgs& a) {
  bench::SweepSpec spec =
      bench::readSweep(a.config, std::vector<std::filesystem::path>(a.add_datasets.begin(), a.add_datasets.end()));
  a.overrides.apply(spec);
  if (a.jobs < 1) throw InputError("must be at least 1", {"", 0, "--jobs"});
  if (a.engine != "local" && a.engine != "slurm") throw InputError("must be local or slurm", {"", 0, "--engine"});
  bench::SweepOptions o;
  o.db = a.db;
  o.dlvins = a.dlvins;
  o.jobs = a.jobs;
  o.rerun_failed = a.rerun_failed;
  o.dry_run = a.dry_run;
  // Ctrl-C / SIGTERM: running runs are stopped and not recorded; what finished stays; the same
  // command resumes.
  const StopOnSignals signals;
  o.cancel = signals.flag();
  if (a.engine == "slurm") {
    // One sbatch --array job over the runs still to do; each task is `dlvins bench sweep-task`,
    // which writes its result file; they are ingested when the job has finished.
    bench::SlurmOptions so;
    so.sbatch_args = a.slurm_args;
    so.max_parallel = a.slurm_max_parallel;
    so.task_time_limit_s = spec.timeout_s + 120.0;  // the run's own limit, plus its evaluation
    so.work_dir = bench::runsRoot(spec, a.db) / "slurm";
    so.job_name = "dlvins-" + spec.name;
    if (!bench::slurmAvailable(so))
      throw InputError("sbatch does not run here (is Slurm installed and SLURM_CONF set?)", {"", 0, "--engine"});
    std::vector<std::string> task{
        std::filesystem::absolute(a.dlvins.empty() ? bench::selfExecutable() : std::filesystem::path(a.dlvins)).string(),
        "bench", "sweep-task", "--config", spec.file.string(), "--db", std::filesystem::absolute(a.db).string()};
    for (const auto& f : a.add_datasets) {
      task.push_back("--add-datasets");
      task.push_back(std::filesystem::absolute(f).string());
    }
    a.overrides.forward(task);
    o.remote = [so, task](const std::vector<std::size_t>& indices, std::ostream& out) {
      const auto states = bench::runSlurmArray(indices, task, so, [&out](const bench::SlurmProgress& p) {
        out << fmt::format("[slurm] job {}: {} pending | {} running | {} finished of {}{}\n", p.job_id, p.pending,
                           p.running, p.finished, p.total, p.note.empty() ? "" : " (" + p.note + ")")
            << std::flush;
      });
      std::size_t bad = 0;
      std::map<std::size_t, std::string> by_index;
      for (const auto& t : states) {
        bad += t.state == "COMPLETED" ? 0 : 1;
        by_index[t.index] = t.state;
      }
      if (bad) out << fmt::format("[slurm] {} of {} tasks did not complete (logs in {})\n", bad, states.size(),
                                  so.work_dir.string());
      return by_index;
    };
  }
  const bench::SweepOutcome r = bench::runSweep(spec, o, std::cerr);
  if (a.dry_run) return;
  fmt::print("sweep '{}': {} runs; {} already in {}, {} ingested, {} ran ({} failed) in {}{}\n", spec.name, r.total,
             r.already, a.db, r.ingested, r.ran, r.failed, bench::formatDuration(r.wall_s),
             r.interrupted ? fmt::format("; interrupted with {} runs left: run the same command to resume", r.left)
                           : "");
  if (r.interrupted) throw ExitStatus{130};
}

void runTaskCommand(const TaskArgs& a) {
  bench::SweepSpec spec =
      bench::readSweep(a.config, std::vector<std::filesystem::path>(a.add_datasets.begin(), a.add_datasets.end()));
  a.overrides.apply(spec);
  const std::vector<bench::RunSpec> runs = bench::expandSweep(spec);
  if (a.index >= runs.size())
    throw InputError(fmt::format("the sweep has {} runs (indices 0..{})", runs.size(), runs.size() - 1),
                     {"", 0, "--index"});
  const StopOnSignals signals;
  const bench::RunRecord r = bench::executeRun(spec, runs[a.index], bench::describeRun(spec, runs[a.index]),
                                               bench::runsRoot(spec, a.db), bench::selfExecutable(), signals.flag());
  if (r.cancelled) {  // cancelled (scancel, the time limit): no result; the sweep runs it again
    fmt::print("run {}: stopped before it finished; no result written\n", a.index);
    throw ExitStatus{130};
  }
  fmt::print("run {}: {} {} {} repeat {}: {}\n", a.index, r.dataset, r.mode, r.label, r.repeat,
             r.failed ? "FAILED: " + r.failure_reason : fmt::format("ATE {:.4f} m, {:.1f} frames/s", r.ate_odom_m, r.fps));
  // Exit 0 once the result file is written, also for a failed run: the file says so, and the
  // cluster's task state then means "could not produce a result".
}

/// Every row of a results database; InputError when it has none.
std::vector<bench::RunRecord> readRows(const std::string& db) {
  std::vector<bench::RunRecord> rows = bench::ResultStore::openForReading(db).all();
  if (rows.empty()) throw InputError("no runs in the database", {db, 0, "--db"});
  return rows;
}

void runReportCommand(const ReportArgs& a) {
  const std::vector<bench::RunRecord> rows = readRows(a.db);
  const std::string text = bench::renderReport(rows, a.options);
  if (a.out.empty())
    fmt::print("{}", text);
  else
    writeFileAtomically(a.out, text);
}

void runPlotCommand(const PlotArgs& a) {
  const std::vector<bench::RunRecord> rows = readRows(a.db);
  const nlohmann::json d = bench::sweepPlotDescription(rows, a.options);
  const std::vector<std::string> files = runSweepPlotScript(d, a.out, a.formats);
  for (const auto& m : d["missing"]) fmt::print("left out of the trajectory grids (no trajectory): {}\n", m.get<std::string>());
  fmt::print("wrote {} figures in {}\n", files.size(), a.out);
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
  sweep->add_option("--add-datasets", s->add_datasets,
                    "a YAML file with a `datasets:` list (entries as in the sweep file) added to the sweep (repeatable)");
  sweep->add_option("--jobs", s->jobs, "local engine: runs at once (each run uses up to 2 threads)")->capture_default_str();
  sweep->add_option("--engine", s->engine, "local (a process pool) or slurm (one sbatch --array job)")
      ->capture_default_str();
  sweep->add_option("--dlvins", s->dlvins, "the dlvins binary that runs (default: this one)");
  sweep->add_flag("--rerun-failed", s->rerun_failed, "run again the runs recorded as failed");
  sweep->add_flag("--dry-run", s->dry_run, "check the sweep and list the runs still to do; run nothing");
  sweep->add_option("--slurm-arg", s->slurm_args, "slurm engine: an extra sbatch argument (repeatable)");
  sweep->add_option("--slurm-max-parallel", s->slurm_max_parallel, "slurm engine: array throttle (%N), 0 = none");
  s->overrides.add(*sweep);
  sweep->callback([s] { runSweepCommand(*s); });

  auto t = std::make_shared<TaskArgs>();
  CLI::App* task = bench.add_subcommand(
      "sweep-task", "Run one run of a sweep (by index) and write its result.json: what a Slurm array task runs");
  task->add_option("--config", t->config, "the sweep file")->required();
  task->add_option("--db", t->db, "the sweep's database (locates the run folders; not written)")->required();
  task->add_option("--add-datasets", t->add_datasets, "as for sweep (repeatable)");
  task->add_option("--index", t->index, "run index (0-based, in `dlvins bench sweep --dry-run`'s order)")->required();
  t->overrides.add(*task);
  task->callback([t] { runTaskCommand(*t); });

  auto p = std::make_shared<PlotArgs>();
  CLI::App* plot = bench.add_subcommand(
      "plot",
      "Figures from a sweep's database (matplotlib): ATE stereo vs mono, LK vs LightGlue, runtime per stage "
      "(stacked), one ablation curve per axis (e.g. the keypoint cap, the covariance gain), and per sequence the "
      "aligned trajectories of every configuration against ground truth.");
  plot->add_option("--db", p->db, "results database")->required();
  plot->add_option("--out", p->out, "folder for the figures")->required();
  plot->add_option("--formats", p->formats, "comma-separated: png, pdf, svg")->capture_default_str();
  plot->add_option("--unit", p->options.unit, "ATE unit: m | cm | mm")->capture_default_str();
  plot->add_flag("!--no-trajectories", p->options.trajectories, "skip the trajectory grids");
  plot->callback([p] { runPlotCommand(*p); });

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
