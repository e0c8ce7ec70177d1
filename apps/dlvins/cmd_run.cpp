// dlvins run
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <cstdlib>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "common.h"
#include "progress_line.h"
#include "run_output.h"
#include "dlvins/bench/run_task.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/learned_extractors.h"
#include "dlvins/frontend/tracker.h"
#include "dlvins/pipeline/frame_log_writer.h"
#include "dlvins/pipeline/runner.h"

namespace dlvins::app {
namespace {

struct RunArgs {
  std::string dataset;
  std::string out;
  pipeline::RunOptions options;
  std::string dataset_config = "euroc";
  std::string configs_dir;
  std::vector<std::string> config_files;
  std::vector<std::string> assignments;
  bool list_options = false, list_parts = false;
  std::string frontend, mode, source, extractor, tracker, loop;
  bool sequential_flag = false, quiet = false;
  double start_s = -1.0, duration_s = -1.0;
  std::string models_dir;
};

/// The command line of this process, arguments quoted where they need it (summary.json).
std::string commandLine() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string out;
  std::size_t start = 0;
  while (start < all.size()) {
    std::size_t end = all.find('\0', start);
    if (end == std::string::npos) end = all.size();
    std::string arg = all.substr(start, end - start);
    if (arg.find_first_of(" \t'\"$") != std::string::npos) arg = "'" + arg + "'";
    out += (out.empty() ? "" : " ") + arg;
    start = end + 1;
  }
  return out;
}

void runRun(RunArgs a) {
  if (a.list_parts) {
    fmt::print("{}", pipeline::describeParts());
    return;
  }
  // --extractor / --tracker name the front-end's parts: <extractor>_<tracker>, the other part from
  // --frontend (or the default).
  if (!a.extractor.empty() || !a.tracker.empty()) {
    dnn::registerLearnedExtractors();
    const auto [e, t] = frontend::splitFrontendName(a.frontend.empty() ? a.options.frontend : a.frontend);
    a.frontend = (a.extractor.empty() ? e : a.extractor) + "_" + (a.tracker.empty() ? t : a.tracker);
  }
  // Flags come before --set, so --set wins.
  std::vector<std::string> flags;
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"frontend", a.frontend},
                                   {"mode", a.mode},
                                   {"source", a.source},
                                   {"loop.name", a.loop}})
    if (!value.empty()) flags.push_back(key + "=" + value);
  a.assignments.insert(a.assignments.begin(), flags.begin(), flags.end());
  if (a.sequential_flag) a.assignments.push_back("sequential=true");
  // --models-dir: where every learned part looks first (--set wins).
  if (!a.models_dir.empty())
    for (const char* key : {"extractor.models_dir", "matcher.models_dir", "loop.models_dir"})
      a.assignments.insert(a.assignments.begin(), fmt::format("{}={}", key, a.models_dir));
  // --start / --duration: the reader's window (bags seek to it through their index).
  if (a.start_s >= 0.0) a.assignments.insert(a.assignments.begin(), fmt::format("reader.start_s={}", a.start_s));
  if (a.duration_s > 0.0)
    a.assignments.insert(a.assignments.begin(),
                         fmt::format("reader.end_s={}", std::max(a.start_s, 0.0) + a.duration_s));
  pipeline::composeRunOptions(a.options, configsDir(a.configs_dir), a.dataset_config, a.config_files, a.assignments);
  if (a.list_options) {
    config::OptionRegistry registry;
    pipeline::registerRunOptions(a.options, registry);
    fmt::print("options after composing the configuration (set with --set key=value or in a --config file):\n{}",
               registry.describe());
    return;
  }
  if (a.dataset.empty()) throw InputError("is required", {"", 0, "--dataset"});
  if (a.out.empty()) throw InputError("is required", {"", 0, "--out"});
  // Before any work: the folder writable and ours alone; then the previous run's results go.
  if (a.dataset.find("://") == std::string::npos && !std::filesystem::exists(a.dataset))
    throw InputError("dataset not found (no such file or folder)", {a.dataset, 0, "--dataset"});  // before the old results go
  RunOutput output(a.out);
  output.begin();
  // Ctrl-C / SIGTERM: the source is read no further, what was estimated is written (interrupted).
  std::optional<StopOnSignals> signals(std::in_place);
  pipeline::RunHooks hooks;
  hooks.stop = signals->flag();
  hooks.on_pose = [&output](Timestamp t, const SE3& T) { output.pose(t, T); };
  ProgressLine progress(!a.quiet && ProgressLine::stderrIsTerminal());
  hooks.on_progress = [&progress](const pipeline::RunProgress& p) { progress.update(p); };
  // The per-frame rows stream to disk as they come (memory does not grow with the run's length).
  pipeline::FrameLogWriter frame_logs(a.out);
  hooks.on_frame = [&frame_logs](const pipeline::FrameLog& f) { frame_logs.append(f); };
  const pipeline::RunProvenance provenance{bench::softwareVersion(), a.dataset, commandLine(),
                                           pipeline::composedOptionValues(a.options)};
  pipeline::RunResult r;
  try {
    r = pipeline::runPipeline(a.dataset, a.options, hooks);
  } catch (...) {
    progress.finish();
    output.end(true);  // odometry.tum.part (and the CSVs' .part) keep what was estimated before the error
    throw;
  }
  progress.finish();
  signals.reset();
  frame_logs.finish();
  pipeline::writeRunOutputs(r, a.out, &provenance, false);
  output.end(false);
  fmt::print("{} frames in {:.1f} s ({:.1f} frames/s), {} poses, {}, {} resets; wrote {}{}\n", r.frames_in, r.wall_s,
             static_cast<double>(r.frames_in) / std::max(1e-9, r.wall_s), r.odometry.size(),
             r.init_time_s >= 0.0 ? fmt::format("initialized after {:.2f} s", r.init_time_s) : "not initialized",
             r.failures, a.out, r.interrupted ? " (interrupted: the poses until then)" : "");
  int faults = 0;
  for (const auto& [kind, n] : r.fault_counts) faults += n;
  if (faults > 0 && r.stopped_by_fault.empty())
    fmt::print("{} faults in the data, handled by their policies (faults.*): see summary.json\n", faults);
  if (r.interrupted) throw ExitStatus{130};
  if (!r.stopped_by_fault.empty()) {
    fmt::print(stderr,
               "error: stopped by a fault in the data at {}\n  {}; see summary.json (faults) and the faults.* "
               "options (dlvins run --list-options)\n",
               r.stopped_by_fault,
               r.odometry.empty() ? "no pose was estimated before it" : "the poses until then are in odometry.tum");
    throw ExitStatus{5};
  }
  if (r.odometry.empty()) {
    fmt::print(stderr, "error: no pose estimated ({}): no odometry.tum written\n",
               r.reset_reasons.empty() ? "the estimator never initialized" : "last reset: " + r.reset_reasons.back());
    throw ExitStatus{4};
  }
}

}  // namespace

void registerRun(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* cmd =
      app.add_subcommand("run",
                         "Run visual-inertial odometry on a sequence and write odometry.tum, feature_tracker.csv, "
                         "estimator_metrics.csv and summary.json.");
  cmd->add_option("--dataset", a->dataset,
                  "the sequence: an EuRoC/ASL folder (holding mav0/, e.g. one written by dlvins simulate), a ROS 1 "
                  "bag (.bag) or a ROS 2 bag (folder, .db3 or .mcap); see --list-parts");
  cmd->add_option("--out", a->out, "output folder");
  cmd->add_option("--source", a->source, "input kind (see --list-parts); default auto: detected from --dataset");
  cmd->add_option("--frontend", a->frontend,
                  "front-end <extractor>_<tracker>: gftt_lk (default), xfeat_lk, aliked_lk, ...");
  cmd->add_option("--extractor", a->extractor,
                  "the front-end's extractor alone (gftt, xfeat, superpoint, aliked, raco)");
  cmd->add_option("--tracker", a->tracker, "the front-end's tracker alone (lk, lg, nn)");
  cmd->add_option("--mode", a->mode, "stereo (default) or mono");
  cmd->add_option("--loop", a->loop, "loop closer (see --list-parts; default none: odometry only); writes loop.tum");
  cmd->add_option("--start", a->start_s, "skip this many seconds after the first image (= --set reader.start_s)");
  cmd->add_option("--duration", a->duration_s, "process this many seconds from --start (sets reader.end_s)");
  cmd->add_option("--dataset-config", a->dataset_config, "configs/datasets/<name>.yaml to start from")
      ->capture_default_str();
  cmd->add_option("--config", a->config_files, "further YAML files, applied in order (repeatable)");
  cmd->add_option("--set", a->assignments, "key=value, applied last (repeatable), e.g. tracker.max_features=150");
  cmd->add_option("--configs-dir", a->configs_dir,
                  "where configs/ lives (default: the source tree's, or $DLVINS_CONFIG_DIR)");
  cmd->add_flag("--list-options", a->list_options, "print every option with its composed value and exit");
  cmd->add_flag("--list-parts", a->list_parts,
                "print the registered sources, extractors, trackers and verifiers and exit");
  cmd->add_option("--models-dir", a->models_dir,
                  "checkpoints, vocabularies and VLAD centres are looked for here first (sets extractor.models_dir, "
                  "matcher.models_dir and loop.models_dir)");
  cmd->add_flag("--quiet", a->quiet, "no progress line (there is none when stderr is not a terminal)");
  cmd->add_flag("--sequential", a->sequential_flag,
                "run every stage on the caller's thread without the solver's time cap: the same output on every "
                "run and machine (default: front-end and estimator on two threads, solves capped at "
                "estimator.max_solver_time_s)");
  cmd->footer(
      "Outputs in --out: odometry.tum (streamed to odometry.tum.part while running), feature_tracker.csv and "
      "estimator_metrics.csv (one row per frame), summary.json (timings, resets, faults in the data, provenance).\n"
      "Faults in the data (IMU gaps, clock jumps, impossible samples, missing stereo partners, ...) are handled by "
      "the faults.* options (--list-options).\n"
      "Exit status: 0 done; 1 bad input or options (the message names the file, line or key); 4 no pose estimated; "
      "5 stopped by a fault in the data (the poses until then are kept); 130 interrupted (Ctrl-C / SIGTERM: the "
      "poses until then are kept).");
  cmd->callback([a] { runRun(*a); });
}

}  // namespace dlvins::app
