// dlvins plot
#include <memory>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/core/error.h"

namespace dlvins::app {
namespace {

struct PlotArgs {
  CompareArgs compare;
  std::vector<std::string> est;
  std::vector<std::string> labels;
  std::string out;
  std::string title;
};

void runPlot(const PlotArgs& a) {
  if (!a.labels.empty() && a.labels.size() != a.est.size())
    throw InputError(fmt::format("{} labels given for {} estimates", a.labels.size(), a.est.size()),
                     {"", 0, "--label"});
  const io::Trajectory gt = readGroundTruth(a.compare);
  std::vector<io::Trajectory> estimates;
  std::vector<std::string> labels = a.labels;
  for (const auto& path : a.est) {
    estimates.push_back(readEstimate(a.compare, path));
    if (a.labels.empty()) labels.push_back(std::filesystem::path(path).stem().string());
  }
  const eval::AteOptions o = ateOptions(a.compare);
  const std::string title = a.title.empty() ? std::filesystem::path(a.compare.gt).stem().string() : a.title;
  runPlotScript(plotDescription(gt, estimates, labels, o, title), a.out);
  fmt::print("wrote {}\n", a.out);
}

}  // namespace

void registerPlot(CLI::App& app) {
  auto args = std::make_shared<PlotArgs>();
  CLI::App* cmd = app.add_subcommand(
      "plot",
      "Plot aligned estimate(s) over ground truth: top (x-y) and side (x-z) views coloured by position error, and "
      "error over time; several --est go in one figure for comparison. Needs python3-matplotlib.");
  addCompareOptions(*cmd, args->compare, "se3");
  cmd->add_option("--est", args->est, "estimated trajectory file (repeat for several)")->required();
  cmd->add_option("--label", args->labels, "legend label per --est, in order (default: file names)");
  cmd->add_option("--out", args->out, "output PNG file")->required();
  cmd->add_option("--title", args->title, "figure title (default: the ground truth's file name)");
  cmd->callback([args] { runPlot(*args); });
}

}  // namespace dlvins::app
