#include "common.h"

#include <csignal>
#include <cstdlib>
#include <fstream>

#include <fmt/format.h>
#include <unistd.h>

#include "dlvins/core/error.h"
#include "dlvins/core/atomic_write.h"
#include "plot_script.h"

namespace dlvins::app {

namespace {
std::atomic<bool> g_stop{false};
extern "C" void onStopSignal(int sig) {
  g_stop.store(true);
  std::signal(sig, SIG_DFL);  // a second signal ends the process at once
}
}  // namespace

StopOnSignals::StopOnSignals() {
  g_stop = false;
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
}

StopOnSignals::~StopOnSignals() {
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

const std::atomic<bool>* StopOnSignals::flag() const { return &g_stop; }

void addCompareOptions(CLI::App& cmd, CompareArgs& args, const std::string& default_align) {
  args.align = default_align;
  cmd.add_option("--gt", args.gt, "ground-truth trajectory file")->required();
  cmd.add_option("--format", args.format,
                 "format of both files: auto (detect), tum, txyz (t x y z), asl|euroc (ns csv, 8 or 17 columns), "
                 "kitti (12 columns, index association)")
      ->capture_default_str();
  cmd.add_option("--gt-format", args.gt_format, "format of the ground truth only (overrides --format)");
  cmd.add_option("--est-format", args.est_format, "format of the estimate(s) only (overrides --format)");
  cmd.add_option("--align", args.align,
                 "alignment of the estimate onto the ground truth: se3 | sim3 (with scale) | posyaw (position + "
                 "yaw, 4-DoF) | none")
      ->capture_default_str();
  cmd.add_option("--max-diff", args.max_diff_s, "largest stamp difference of an associated pair [s]")
      ->capture_default_str();
  cmd.add_option("--offset", args.offset_s, "time offset added to the estimate's stamps [s]")->capture_default_str();
  cmd.add_option("--n-align", args.n_align, "align on the first N associated poses only (0 = all)")
      ->capture_default_str();
  cmd.add_flag("--allow-duplicate-stamps", args.allow_duplicate_stamps,
               "keep poses that repeat the previous stamp, as evo does (default: report them as an error)");
}

namespace {
io::Trajectory readWith(const std::string& path, const std::string& format, bool allow_duplicates) {
  return io::readTrajectory(path, io::TrajectoryReadOptions{io::parseTrajectoryFormat(format), allow_duplicates,
                                                            "; evo keeps both poses: pass --allow-duplicate-stamps "
                                                            "to do the same"});
}
}  // namespace

io::Trajectory readGroundTruth(const CompareArgs& args) {
  return readWith(args.gt, args.gt_format.empty() ? args.format : args.gt_format, args.allow_duplicate_stamps);
}

io::Trajectory readEstimate(const CompareArgs& args, const std::string& path) {
  return readWith(path, args.est_format.empty() ? args.format : args.est_format, args.allow_duplicate_stamps);
}

eval::AteOptions ateOptions(const CompareArgs& args) {
  eval::AteOptions o;
  o.align = eval::parseAlignMode(args.align);
  if (!(args.max_diff_s >= 0.0)) throw InputError("must be >= 0", {"", 0, "--max-diff"});
  if (args.n_align < 0) throw InputError("must be >= 0", {"", 0, "--n-align"});
  o.association.max_diff_s = args.max_diff_s;
  o.association.offset_s = args.offset_s;
  o.n_align = args.n_align;
  return o;
}

nlohmann::json ateJson(const eval::AteResult& r, const eval::AteOptions& o, bool with_samples) {
  nlohmann::json j;
  j["pairs"] = r.pairs;
  j["rmse"] = r.stats.rmse;
  j["mean"] = r.stats.mean;
  j["median"] = r.stats.median;
  j["std"] = r.stats.std;
  j["min"] = r.stats.min;
  j["max"] = r.stats.max;
  j["sse"] = r.stats.sse;
  j["scale"] = r.scale;
  j["gt_length_m"] = r.gt_length_m;
  j["failed"] = r.failed;
  j["failure_reason"] = r.failure_reason;
  j["align"] = eval::alignModeName(o.align);
  j["max_diff_s"] = o.association.max_diff_s;
  j["offset_s"] = o.association.offset_s;
  j["n_align"] = o.n_align;
  const Eigen::Matrix3d& R = r.alignment.R;
  j["alignment"] = {{"R", {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)}},
                    {"t", {r.alignment.t.x(), r.alignment.t.y(), r.alignment.t.z()}},
                    {"scale", r.alignment.scale}};
  if (with_samples) {
    auto& s = j["samples"];
    s["t"] = nlohmann::json::array();
    s["error"] = r.errors;
    for (const auto t : r.stamps) s["t"].push_back(toSeconds(t));
  }
  return j;
}

void writeJson(const nlohmann::json& json, const std::filesystem::path& path) {
  writeFileAtomically(path, json.dump(2) + "\n");
}

namespace {

std::string pythonInterpreter() {
  if (const char* env = std::getenv("DLVINS_PYTHON")) return env;
  // Debian's interpreter has python3-matplotlib; a pyenv/venv python3 on PATH may not.
  if (std::filesystem::exists("/usr/bin/python3")) return "/usr/bin/python3";
  return "python3";
}

std::string shellQuote(const std::string& s) {
  std::string out = "'";
  for (const char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

namespace {
/// Runs an embedded plot script on a JSON description with further arguments; returns its output.
std::string runEmbeddedScript(const char* text, const std::string& name, const nlohmann::json& description,
                              const std::vector<std::string>& args, const std::filesystem::path& target) {
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("dlvins_plot_{}", ::getpid());
  std::filesystem::create_directories(dir);
  const auto script = dir / name;
  const auto data = dir / "plot.json";
  writeFileAtomically(script, text);
  writeFileAtomically(data, description.dump());
  std::string cmd = fmt::format("{} {} {}", shellQuote(pythonInterpreter()), shellQuote(script.string()),
                                shellQuote(data.string()));
  for (const auto& a : args) cmd += " " + shellQuote(a);
  cmd += " 2>&1";
  std::string output;
  int status = -1;
  if (FILE* pipe = ::popen(cmd.c_str(), "r")) {
    char buffer[512];
    while (std::fgets(buffer, sizeof buffer, pipe)) output += buffer;
    status = ::pclose(pipe);
  }
  std::filesystem::remove_all(dir);
  if (status != 0) {
    std::string hint;
    if (output.find("No module named") != std::string::npos)
      hint = " (python3-matplotlib is missing: run scripts/install-deps.sh, or set DLVINS_PYTHON)";
    throw InputError(fmt::format("plotting failed{}:\n{}", hint, output), {target.string(), 0, ""});
  }
  return output;
}
}  // namespace

void runPlotScript(const nlohmann::json& description, const std::filesystem::path& png) {
  if (png.has_parent_path()) std::filesystem::create_directories(png.parent_path());
  runEmbeddedScript(plotScript(), "plot_trajectories.py", description, {png.string()}, png);
}

std::vector<std::string> runSweepPlotScript(const nlohmann::json& description, const std::filesystem::path& out_dir,
                                            const std::string& formats) {
  std::filesystem::create_directories(out_dir);
  const std::string output =
      runEmbeddedScript(sweepPlotScript(), "plot_sweep.py", description, {out_dir.string(), formats}, out_dir);
  std::vector<std::string> files;
  std::size_t start = 0;
  while (start < output.size()) {
    const std::size_t end = output.find('\n', start);
    const std::string line = output.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (!line.empty() && std::filesystem::is_regular_file(line)) files.push_back(line);  // not a warning line
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return files;
}

nlohmann::json plotDescription(const io::Trajectory& gt, const std::vector<io::Trajectory>& estimates,
                               const std::vector<std::string>& labels, const eval::AteOptions& options,
                               const std::string& title) {
  nlohmann::json d;
  d["title"] = title;
  d["align"] = eval::alignModeName(options.align);
  Timestamp t_min = gt.stamps.back(), t_max = gt.stamps.front();
  auto& ests = d["estimates"] = nlohmann::json::array();
  for (std::size_t k = 0; k < estimates.size(); ++k) {
    const eval::AteResult r = eval::computeAte(gt, estimates[k], options);
    if (r.pairs == 0 || r.est_aligned.empty())
      throw InputError("cannot plot: " + r.failure_reason, {estimates[k].source, 0, ""});
    nlohmann::json e;
    e["label"] = labels[k];
    e["rmse"] = r.stats.rmse;
    e["failed"] = r.failed;
    e["t"] = nlohmann::json::array();
    e["xyz"] = nlohmann::json::array();
    for (std::size_t i = 0; i < r.stamps.size(); ++i) {
      e["t"].push_back(toSeconds(r.stamps[i]));
      e["xyz"].push_back({r.est_aligned[i].x(), r.est_aligned[i].y(), r.est_aligned[i].z()});
    }
    e["error"] = r.errors;
    t_min = std::min(t_min, r.stamps.front());
    t_max = std::max(t_max, r.stamps.back());
    ests.push_back(std::move(e));
  }
  auto& g = d["gt"];
  g["t"] = nlohmann::json::array();
  g["xyz"] = nlohmann::json::array();
  for (std::size_t i = 0; i < gt.size(); ++i) {
    if (gt.stamps[i] < t_min || gt.stamps[i] > t_max) continue;
    g["t"].push_back(toSeconds(gt.stamps[i]));
    const auto& p = gt.poses[i].translation();
    g["xyz"].push_back({p.x(), p.y(), p.z()});
  }
  d["index_stamps"] = gt.index_stamps;
  return d;
}

std::filesystem::path configsDir(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv("DLVINS_CONFIG_DIR")) return env;
  return DLVINS_DEFAULT_CONFIG_DIR;
}

}  // namespace dlvins::app
