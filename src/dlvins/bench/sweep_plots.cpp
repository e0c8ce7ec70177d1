#include "dlvins/bench/sweep_plots.h"

#include <cmath>
#include <filesystem>
#include <map>

#include "dlvins/bench/report.h"
#include "dlvins/core/error.h"
#include "dlvins/eval/ate.h"
#include "dlvins/io/trajectory_io.h"

namespace dlvins::bench {
namespace {

nlohmann::json finite(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json stageMeans(const std::vector<const RunRecord*>& runs) {
  nlohmann::json out = nlohmann::json::object();
  for (const char* s : {"extract", "track", "frontend", "estimator", "loop"}) {
    double sum = 0;
    int n = 0;
    for (const RunRecord* r : runs)
      if (r->stages.contains(s) && r->stages[s].contains("mean") && r->stages[s]["mean"].is_number()) {
        sum += r->stages[s]["mean"].get<double>();
        ++n;
      }
    if (n > 0) out[s] = sum / n;
  }
  return out;
}

nlohmann::json thin(const std::vector<Eigen::Vector3d>& p, std::size_t max_points) {
  nlohmann::json xy = nlohmann::json::array();
  const std::size_t step = std::max<std::size_t>(1, (p.size() + max_points - 1) / std::max<std::size_t>(1, max_points));
  for (std::size_t k = 0; k < p.size(); k += step) xy.push_back({p[k].x(), p[k].y()});
  return xy;
}

}  // namespace

nlohmann::json sweepPlotDescription(const std::vector<RunRecord>& given, const PlotOptions& o) {
  const std::vector<RunRecord> rows = distinctLabels(given);
  const std::map<std::string, double> units{{"m", 1.0}, {"cm", 100.0}, {"mm", 1000.0}};
  if (!units.count(o.unit)) throw InputError("must be m, cm or mm", {"", 0, "--unit"});
  nlohmann::json d;
  d["unit"] = o.unit;
  d["scale"] = units.at(o.unit);
  // Cells, with what the figures group by.
  std::map<std::tuple<std::string, std::string, std::string>, std::vector<const RunRecord*>> members;
  for (const auto& r : rows) members[{r.dataset, r.mode, r.label}].push_back(&r);
  auto& cells = d["cells"] = nlohmann::json::array();
  for (const Cell& c : aggregate(rows)) {
    const auto& runs = members[{c.dataset, c.mode, c.configuration}];
    const RunRecord& first = *runs.front();
    nlohmann::json axes = nlohmann::json::parse(first.axes.empty() ? "{}" : first.axes, nullptr, false);
    if (!axes.is_object()) axes = nlohmann::json::object();
    cells.push_back({{"dataset", c.dataset},
                     {"group", c.group},
                     {"mode", c.mode},
                     {"configuration", c.configuration},
                     {"frontend", first.frontend},
                     {"loop", first.loop},
                     {"base", first.frontend + (first.loop != "none" ? " " + first.loop : "")},
                     {"axes", axes},
                     {"runs", c.runs},
                     {"failed", c.isFailure()},
                     {"ate_mean", finite(c.ate_mean)},
                     {"ate_std", finite(c.ate_std)},
                     {"ate_loop_mean", finite(c.ate_loop_mean)},
                     {"fps", finite(c.fps_mean)},
                     {"stages", stageMeans(runs)}});
  }
  // Trajectory grids: the first repeat that has a trajectory, per cell.
  auto& trajectories = d["trajectories"] = nlohmann::json::array();
  auto& missing = d["missing"] = nlohmann::json::array();
  if (o.trajectories) {
    std::map<std::string, io::Trajectory> gts;
    for (const auto& [key, runs] : members) {
      const RunRecord* pick = nullptr;
      for (const RunRecord* r : runs)
        if (std::filesystem::exists(std::filesystem::path(r->out_dir) / "odometry.tum") && (!pick || r->repeat < pick->repeat))
          pick = r;
      if (!pick) {
        missing.push_back(runs.front()->out_dir);
        continue;
      }
      try {
        if (!gts.count(pick->ground_truth)) {
          io::TrajectoryReadOptions ro;
          ro.format = io::parseTrajectoryFormat(pick->gt_format.empty() ? "auto" : pick->gt_format);
          gts[pick->ground_truth] = io::readTrajectory(pick->ground_truth, ro);
        }
        const io::Trajectory& gt = gts[pick->ground_truth];
        eval::AteOptions ao;
        ao.align = eval::parseAlignMode(pick->align.empty() ? "se3" : pick->align);
        ao.association.max_diff_s = std::isfinite(pick->max_diff_s) ? pick->max_diff_s : 0.01;
        const auto file = std::filesystem::path(pick->out_dir) / (pick->loop != "none" && std::filesystem::exists(
                                                                        std::filesystem::path(pick->out_dir) / "loop_final.tum")
                                                                      ? "loop_final.tum"
                                                                      : "odometry.tum");
        const eval::AteResult a = eval::computeAte(gt, io::readTrajectory(file, io::TrajectoryFormat::Tum), ao);
        if (a.pairs == 0) {
          missing.push_back(pick->out_dir);
          continue;
        }
        trajectories.push_back({{"dataset", pick->dataset},
                                {"mode", pick->mode},
                                {"configuration", pick->label},
                                {"file", file.filename().string()},
                                {"failed", pick->failed},
                                {"rmse", a.stats.rmse},
                                {"gt_xy", thin(a.gt_positions, o.max_points)},
                                {"est_xy", thin(a.est_aligned, o.max_points)}});
      } catch (const std::exception&) {
        missing.push_back(pick->out_dir);
      }
    }
  }
  return d;
}

}  // namespace dlvins::bench
