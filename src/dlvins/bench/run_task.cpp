#include "dlvins/bench/run_task.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <thread>

#include <fmt/format.h>

#include "dlvins/bench/capture_command.h"
#include "dlvins/bench/process.h"
#include "dlvins/config/option_registry.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/eval/ate.h"
#include "dlvins/eval/rpe.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/pipeline/runner.h"

namespace dlvins::bench {
namespace {

namespace fs = std::filesystem;

std::string hex64(std::uint64_t v) { return fmt::format("{:016x}", v); }

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string nowUtc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string sanitize(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') c = '_';
  return s;
}

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
double number(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : NAN;
}

fs::path configsDirOf(const SweepSpec& spec) {
  if (!spec.configs_dir.empty()) return spec.configs_dir;
  if (const char* env = std::getenv("DLVINS_CONFIG_DIR")) return env;
  return fs::path(DLVINS_SOURCE_DIR) / "configs";
}

/// ATE of `file` against the dataset's ground truth.
eval::AteResult ateOf(const SweepDataset& d, const fs::path& file, const io::Trajectory& gt) {
  const io::Trajectory est = io::readTrajectory(file, io::TrajectoryFormat::Tum);
  eval::AteOptions o;
  o.align = eval::parseAlignMode(d.align);
  o.association.max_diff_s = d.max_diff_s;
  return eval::computeAte(gt, est, o);
}

void evaluate(const SweepSpec& spec, const SweepDataset& d, const fs::path& dir, RunRecord& r) {
  io::TrajectoryReadOptions ro;
  ro.format = io::parseTrajectoryFormat(d.gt_format);
  const io::Trajectory gt = io::readTrajectory(d.ground_truth, ro);
  const fs::path odometry = dir / "odometry.tum";
  if (!fs::exists(odometry)) {
    r.failed = true;
    r.failure_reason = "no odometry.tum (the run wrote no pose)";
  } else {
    const eval::AteResult a = ateOf(d, odometry, gt);
    r.path_m = a.gt_length_m;
    r.poses = static_cast<long>(io::readTrajectory(odometry, io::TrajectoryFormat::Tum).size());
    if (a.pairs > 0) r.ate_odom_m = a.stats.rmse;
    if (a.failed) {
      r.failed = true;
      r.failure_reason = a.failure_reason;
    } else {
      eval::RpeOptions o;
      o.delta = spec.rpe_delta;
      o.unit = eval::parseDeltaUnit(spec.rpe_unit);
      o.association.max_diff_s = d.max_diff_s;
      try {
        const eval::RpeResult rpe =
            eval::computeRpe(gt, io::readTrajectory(odometry, io::TrajectoryFormat::Tum), o);
        r.rpe_trans_m = rpe.translation.rmse;
        r.rpe_rot_deg = rpe.rotation.rmse;
      } catch (const InputError&) {
        // too short for one pair at that distance: no RPE, not a failure
      }
    }
  }
  if (r.loop != "none") {
    const fs::path final_file = dir / "loop_final.tum", online = dir / "loop.tum";
    const fs::path loop_file = fs::exists(final_file) ? final_file : online;
    if (fs::exists(loop_file)) {
      const eval::AteResult a = ateOf(d, loop_file, gt);
      if (a.pairs > 0) r.ate_loop_m = a.stats.rmse;
      if (a.failed) r.loop_failure = a.failure_reason;
    } else {
      r.loop_failure = "no loop-closed trajectory";
    }
    if (fs::exists(online)) {
      const eval::AteResult a = ateOf(d, online, gt);
      if (a.pairs > 0 && !a.failed) r.ate_loop_online_m = a.stats.rmse;
    }
  }
  const fs::path summary = dir / "summary.json";
  if (fs::exists(summary)) {
    try {
      std::ifstream in(summary);
      const nlohmann::json s = nlohmann::json::parse(in);
      r.fps = number(s, "fps");
      r.wall_s = number(s, "wall_s");
      r.init_time_s = number(s, "init_time_s");
      r.frames = s.value("frames_in", 0L);
      r.resets = s.value("failures", 0L);
      if (s.contains("timing_ms")) r.stages = s["timing_ms"];
    } catch (const nlohmann::json::exception& e) {
      r.failed = true;
      r.failure_reason = fmt::format("unreadable summary.json: {}", e.what());
    }
  }
}

}  // namespace

std::string runKey(const std::string& config_hash, const SweepSpec& spec, const SweepDataset& d, int repeat) {
  // What ran (the configuration, the data) and how it was judged (ground truth, its format,
  // alignment, tolerance, RPE pairs).
  return fmt::format("{}|{}|{}|{}|{}|{}|{}|{}{}|{}", config_hash, d.name, d.path.string(), d.ground_truth.string(),
                     d.gt_format, d.align, d.max_diff_s, spec.rpe_delta, spec.rpe_unit, repeat);
}

nlohmann::json RunRecord::toJson() const {
  return {{"run_key", run_key},
          {"config_hash", config_hash},
          {"config", config_json},
          {"sweep", sweep},
          {"dataset", dataset},
          {"dataset_group", dataset_group},
          {"dataset_path", dataset_path},
          {"ground_truth", ground_truth},
          {"gt_format", gt_format},
          {"align", align},
          {"max_diff_s", number(max_diff_s)},
          {"frontend", frontend},
          {"mode", mode},
          {"loop", loop},
          {"axes", axes},
          {"label", label},
          {"repeat", repeat},
          {"failed", failed},
          {"failure_reason", failure_reason},
          {"ate_odom_m", number(ate_odom_m)},
          {"ate_loop_m", number(ate_loop_m)},
          {"ate_loop_online_m", number(ate_loop_online_m)},
          {"loop_failure", loop_failure},
          {"rpe_trans_m", number(rpe_trans_m)},
          {"rpe_rot_deg", number(rpe_rot_deg)},
          {"path_m", number(path_m)},
          {"fps", number(fps)},
          {"wall_s", number(wall_s)},
          {"init_time_s", number(init_time_s)},
          {"frames", frames},
          {"poses", poses},
          {"resets", resets},
          {"stages", stages},
          {"exit_code", exit_code},
          {"out_dir", out_dir},
          {"version", version},
          {"machine", machine},
          {"started_at", started_at},
          {"finished_at", finished_at}};
}

RunRecord RunRecord::fromJson(const nlohmann::json& j) {
  RunRecord r;
  const auto text = [&j](const char* k) { return j.contains(k) && j[k].is_string() ? j[k].get<std::string>() : ""; };
  r.run_key = text("run_key");
  r.config_hash = text("config_hash");
  r.config_json = text("config");
  r.sweep = text("sweep");
  r.dataset = text("dataset");
  r.dataset_group = text("dataset_group");
  r.dataset_path = text("dataset_path");
  r.ground_truth = text("ground_truth");
  r.gt_format = text("gt_format");
  r.align = text("align");
  r.max_diff_s = number(j, "max_diff_s");
  r.frontend = text("frontend");
  r.mode = text("mode");
  r.loop = text("loop");
  r.axes = text("axes");
  r.label = text("label");
  r.repeat = j.value("repeat", 0);
  r.failed = j.value("failed", false);
  r.failure_reason = text("failure_reason");
  r.ate_odom_m = number(j, "ate_odom_m");
  r.ate_loop_m = number(j, "ate_loop_m");
  r.ate_loop_online_m = number(j, "ate_loop_online_m");
  r.loop_failure = text("loop_failure");
  r.rpe_trans_m = number(j, "rpe_trans_m");
  r.rpe_rot_deg = number(j, "rpe_rot_deg");
  r.path_m = number(j, "path_m");
  r.fps = number(j, "fps");
  r.wall_s = number(j, "wall_s");
  r.init_time_s = number(j, "init_time_s");
  r.frames = j.value("frames", 0L);
  r.poses = j.value("poses", 0L);
  r.resets = j.value("resets", 0L);
  if (j.contains("stages") && j["stages"].is_object()) r.stages = j["stages"];
  r.exit_code = j.value("exit_code", 0);
  r.out_dir = text("out_dir");
  r.version = text("version");
  r.machine = text("machine");
  r.started_at = text("started_at");
  r.finished_at = text("finished_at");
  if (r.run_key.empty()) throw InputError("a run result without run_key", {"", 0, "run_key"});
  return r;
}

RunRecord describeRun(const SweepSpec& spec, const RunSpec& run) {
  const SweepDataset& d = spec.datasets.at(run.dataset);
  pipeline::RunOptions o;
  std::vector<std::string> assignments{"frontend=" + run.frontend, "mode=" + run.mode, "loop.name=" + run.loop};
  if (d.start_s >= 0.0) assignments.push_back(fmt::format("reader.start_s={}", d.start_s));
  if (d.duration_s > 0.0) assignments.push_back(fmt::format("reader.end_s={}", std::max(d.start_s, 0.0) + d.duration_s));
  for (const auto& a : run.assignments(spec)) assignments.push_back(a);
  if (spec.sequential) assignments.push_back("sequential=true");
  std::vector<std::string> files = d.config_files;
  files.insert(files.end(), spec.config_files.begin(), spec.config_files.end());
  pipeline::composeRunOptions(o, configsDirOf(spec), d.dataset_config, files, assignments);
  config::OptionRegistry registry;
  pipeline::registerRunOptions(o, registry);
  nlohmann::ordered_json config = nlohmann::ordered_json::object();
  for (const auto& key : registry.keys()) config[key] = registry.value(key);
  RunRecord r;
  r.config_json = config.dump();
  r.config_hash = hex64(fnv1a(r.config_json));
  r.sweep = spec.name;
  r.dataset = d.name;
  r.dataset_group = d.group;
  r.dataset_path = d.path.string();
  r.ground_truth = d.ground_truth.string();
  r.gt_format = d.gt_format;
  r.align = d.align;
  r.max_diff_s = d.max_diff_s;
  r.frontend = run.frontend;
  r.mode = run.mode;
  r.loop = run.loop;
  r.axes = run.axesJson();
  r.label = run.configurationLabel();
  r.repeat = run.repeat;
  r.run_key = runKey(r.config_hash, spec, d, run.repeat);
  return r;
}

fs::path runFolder(const fs::path& out_root, const RunRecord& r) {
  std::string name = r.frontend + "_" + r.mode;
  if (r.loop != "none") name += "_" + r.loop;
  // The key's hash: a second sweep judging the same runs differently gets folders of its own.
  return out_root / sanitize(r.dataset) / sanitize(fmt::format("{}_{}_r{}", name, hex64(fnv1a(r.run_key)).substr(0, 10), r.repeat));
}

RunRecord executeRun(const SweepSpec& spec, const RunSpec& run, RunRecord described, const fs::path& out_root,
                     const fs::path& dlvins, const std::atomic<bool>* cancel) {
  RunRecord r = std::move(described);
  const SweepDataset& d = spec.datasets.at(run.dataset);
  const fs::path dir = runFolder(out_root, r);
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  r.out_dir = dir.string();
  r.version = softwareVersion();
  r.machine = machineDescription();
  r.started_at = nowUtc();
  std::vector<std::string> argv{dlvins.string(), "run", "--dataset", d.path.string(), "--out", dir.string(),
                                "--frontend", run.frontend, "--mode", run.mode, "--loop", run.loop,
                                "--dataset-config", d.dataset_config};
  if (!spec.configs_dir.empty()) argv.insert(argv.end(), {"--configs-dir", spec.configs_dir.string()});
  for (const auto& f : d.config_files) argv.insert(argv.end(), {"--config", f});
  for (const auto& f : spec.config_files) argv.insert(argv.end(), {"--config", f});
  for (const auto& a : run.assignments(spec)) argv.insert(argv.end(), {"--set", a});
  if (d.start_s >= 0.0) argv.insert(argv.end(), {"--start", fmt::format("{}", d.start_s)});
  if (d.duration_s > 0.0) argv.insert(argv.end(), {"--duration", fmt::format("{}", d.duration_s)});
  if (spec.sequential) argv.push_back("--sequential");
  {
    std::ofstream log(dir / "run.log");
    for (const auto& a : argv) log << a << ' ';
    log << '\n';
  }
  const ProcessResult p = runProcess(argv, dir / "run.log", spec.timeout_s, cancel);
  r.exit_code = p.signal ? 128 + p.signal : p.exit_code;
  if (p.cancelled) {  // stopped by the sweep, not a result: no result.json, the run stays to do
    r.cancelled = true;
    return r;
  }
  try {
    evaluate(spec, d, dir, r);
  } catch (const std::exception& e) {
    r.failed = true;
    r.failure_reason = fmt::format("evaluation: {}", e.what());
  }
  if (!p.ok()) {  // the process's own failure comes first: the figures of a crashed run do not count
    r.failed = true;
    r.failure_reason = fmt::format("dlvins run: {} (see {})", p.describe(), (dir / "run.log").string()) +
                       (r.failure_reason.empty() ? "" : "; " + r.failure_reason);
  }
  r.finished_at = nowUtc();
  writeFileAtomically(dir / "result.json", r.toJson().dump(2) + "\n");
  return r;
}

std::string softwareVersion() {
  static const std::string version = [] {
    const CommandOutput git =
        captureCommand({"git", "-C", DLVINS_SOURCE_DIR, "describe", "--always", "--dirty", "--abbrev=12"}, 10.0);
    std::string out = git.out;
    while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
    if (git.exit_code == 0 && !out.empty() && out.find('\n') == std::string::npos) return "dlvins 0.1.0 (" + out + ")";
    return std::string("dlvins 0.1.0");
  }();
  return version;
}

std::string machineDescription() {
  static const std::string machine = [] {
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    std::string cpu = "unknown CPU";
    std::ifstream in("/proc/cpuinfo");
    for (std::string line; std::getline(in, line);)
      if (line.rfind("model name", 0) == 0) {
        const auto colon = line.find(':');
        if (colon != std::string::npos) cpu = line.substr(colon + 2);
        break;
      }
    return fmt::format("{} | {} | {} cores", host, cpu, std::thread::hardware_concurrency());
  }();
  return machine;
}

}  // namespace dlvins::bench
