#pragma once
/// \file
/// Pieces shared by the subcommands.

#include <atomic>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "dlvins/eval/ate.h"
#include "dlvins/io/trajectory_io.h"

namespace dlvins::app {

/// Options of every command that compares an estimate with ground truth.
struct CompareArgs {
  std::string gt;
  std::string format = "auto";
  std::string gt_format;   ///< overrides format for the ground truth
  std::string est_format;  ///< overrides format for the estimate(s)
  std::string align = "se3";
  double max_diff_s = 0.01;
  double offset_s = 0.0;
  int n_align = 0;
  bool allow_duplicate_stamps = false;
};

/// Adds --gt, --format, --gt-format, --est-format, --max-diff, --offset, --n-align and --align
/// (with the given default) to `cmd`.
void addCompareOptions(CLI::App& cmd, CompareArgs& args, const std::string& default_align);

/// Reads the ground truth with the --format / --gt-format choice.
io::Trajectory readGroundTruth(const CompareArgs& args);
/// Reads an estimate with the --format / --est-format choice.
io::Trajectory readEstimate(const CompareArgs& args, const std::string& path);

eval::AteOptions ateOptions(const CompareArgs& args);

/// JSON of an ATE result (summary fields, alignment); `with_samples` adds per-pose arrays.
nlohmann::json ateJson(const eval::AteResult& result, const eval::AteOptions& options, bool with_samples = false);

/// Writes pretty JSON atomically; InputError naming the path on failure.
void writeJson(const nlohmann::json& json, const std::filesystem::path& path);

/// Thrown by a command that finished but must exit with a non-zero status (no message printed:
/// the command has said why).
struct ExitStatus {
  int code = 1;
};

/// SIGINT / SIGTERM set the returned flag while a StopOnSignals lives (a second signal gets the
/// default action: it ends the process at once); the default handlers come back after it.
class StopOnSignals {
 public:
  StopOnSignals();
  ~StopOnSignals();
  StopOnSignals(const StopOnSignals&) = delete;
  StopOnSignals& operator=(const StopOnSignals&) = delete;
  const std::atomic<bool>* flag() const;
};

/// Where configs/ lives: `given`, else $DLVINS_CONFIG_DIR, else the source tree's.
std::filesystem::path configsDir(const std::string& given);

/// Registration of the subcommands.
void registerBag(CLI::App& app);
void registerEval(CLI::App& app);
void registerPlot(CLI::App& app);
void registerDemo(CLI::App& app);
void registerSimulate(CLI::App& app);
void registerRun(CLI::App& app);
void registerModels(CLI::App& app);
void registerExtract(CLI::App& app);
void registerBench(CLI::App& app);
void registerMatch(CLI::App& app);
void registerVocab(CLI::App& app);
/// `dlvins bench match`, under the bench command.
void registerBenchMatch(CLI::App& bench);
/// `dlvins bench sweep | sweep-task | report`, under the bench command.
void registerBenchSweep(CLI::App& bench);

/// Runs the plot script on a JSON description; InputError when python/matplotlib is missing or the
/// script fails.
void runPlotScript(const nlohmann::json& description, const std::filesystem::path& png);
/// Runs tools/plot_sweep.py (embedded) on a sweep's plot description; returns the files written.
std::vector<std::string> runSweepPlotScript(const nlohmann::json& description, const std::filesystem::path& out_dir,
                                            const std::string& formats);

/// Builds the plot description of one ground truth and several estimates.
nlohmann::json plotDescription(const io::Trajectory& gt, const std::vector<io::Trajectory>& estimates,
                               const std::vector<std::string>& labels, const eval::AteOptions& options,
                               const std::string& title);

}  // namespace dlvins::app
