#include "dlvins/bench/sweep_spec.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "dlvins/config/yaml_file.h"
#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/trajectory_io.h"

namespace dlvins::bench {
namespace {

namespace fs = std::filesystem;

void checkKeys(const config::YamlFile& y, const YAML::Node& node, const std::set<std::string>& allowed,
               const std::string& where) {
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    if (!allowed.count(key))
      throw InputError(fmt::format("unknown key in {} (known: {})", where, fmt::join(allowed, ", ")), y.at(kv.first, key));
  }
}

/// Options the sweep sets itself from its lists: `set:` or `axes:` must not change them behind
/// the table's back (a row saying stereo for a mono run).
void checkNotReserved(const config::YamlFile& y, const YAML::Node& node, const std::string& key,
                      const std::string& where) {
  static const std::map<std::string, std::string> kReserved{{"frontend", "frontends:"},
                                                            {"mode", "modes:"},
                                                            {"loop.name", "loops:"},
                                                            {"sequential", "sequential:"},
                                                            {"reader.start_s", "a dataset's start:"},
                                                            {"reader.end_s", "a dataset's duration:"}};
  if (const auto it = kReserved.find(key); it != kReserved.end())
    throw InputError(fmt::format("'{}' is set by the sweep itself: use {} instead", key, it->second), y.at(node, where));
}

void checkAssignments(const config::YamlFile& y, const YAML::Node& node, const std::vector<std::string>& list,
                      const std::string& where) {
  for (const auto& a : list) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InputError(fmt::format("'{}' is not key=value", a), y.at(node, where));
    checkNotReserved(y, node, a.substr(0, eq), where);
  }
}

std::vector<std::string> textList(const config::YamlFile& y, const YAML::Node& parent, const std::string& key) {
  const YAML::Node n = parent[key];
  std::vector<std::string> out;
  if (n.IsScalar()) {
    out.push_back(n.as<std::string>());
  } else if (n.IsSequence()) {
    for (const auto& v : n) {
      if (!v.IsScalar()) throw InputError("must be a list of values", y.at(v, key));
      out.push_back(v.as<std::string>());
    }
  } else {
    throw InputError("must be a value or a list of values", y.at(n, key));
  }
  if (out.empty()) throw InputError("must not be empty", y.at(n, key));
  return out;
}

fs::path resolve(const fs::path& base, const std::string& p) {
  const fs::path path(p);
  return (path.is_absolute() ? path : base / path).lexically_normal();
}

/// The dataset's image span [first, last] (ns), {0, 0} when it cannot be told cheaply.
std::pair<std::int64_t, std::int64_t> imageSpan(const fs::path& path) {
  if (fs::is_directory(path / "mav0" / "cam0")) {
    const io::EurocImageList list = io::readEurocImageList(path / "mav0" / "cam0");
    if (list.stamps.empty()) return {0, 0};
    return {list.stamps.front(), list.stamps.back()};
  }
  if (fs::is_directory(path / "cam0")) {  // the mav0 folder itself
    const io::EurocImageList list = io::readEurocImageList(path / "cam0");
    if (list.stamps.empty()) return {0, 0};
    return {list.stamps.front(), list.stamps.back()};
  }
  try {
    const auto bag = io::bag::openBag(path);
    std::int64_t first = 0, last = 0;
    for (const auto& t : bag->topics()) {
      if (t.type.find("Image") == std::string::npos || t.message_count == 0) continue;
      first = first == 0 ? t.first_ns : std::min(first, t.first_ns);
      last = std::max(last, t.last_ns);
    }
    return {first, last};
  } catch (const InputError&) {
    return {0, 0};  // not a bag this build reads: `dlvins run` will say what it is
  }
}

void checkCoverage(SweepDataset& d, const config::YamlFile& y, const YAML::Node& node) {
  auto [first, last] = imageSpan(d.path);
  if (first == 0 && last == 0) return;
  if (d.start_s > 0) first += static_cast<std::int64_t>(d.start_s * 1e9);
  if (d.duration_s > 0) last = std::min(last, first + static_cast<std::int64_t>(d.duration_s * 1e9));
  d.first_image_ns = first;
  d.last_image_ns = last;
  io::TrajectoryReadOptions ro;
  ro.format = io::parseTrajectoryFormat(d.gt_format);
  const io::Trajectory gt = io::readTrajectory(d.ground_truth, ro);
  if (gt.stamps.empty()) throw InputError("the ground truth has no poses", y.at(node["ground_truth"], "ground_truth"));
  const std::int64_t a = std::max(first, gt.stamps.front()), b = std::min(last, gt.stamps.back());
  const double covered = last > first ? static_cast<double>(std::max<std::int64_t>(0, b - a)) / (last - first) : 1.0;
  if (covered < 0.5)
    throw InputError(fmt::format("the ground truth [{:.3f}, {:.3f}] s covers {:.0f} % of the dataset's images "
                                 "[{:.3f}, {:.3f}] s (at least 50 % needed): another sequence's ground truth?",
                                 gt.stamps.front() * 1e-9, gt.stamps.back() * 1e-9, 100 * covered, first * 1e-9,
                                 last * 1e-9),
                     y.at(node["ground_truth"], "ground_truth"));
}

SweepDataset readDataset(const config::YamlFile& y, const YAML::Node& node, const fs::path& base) {
  if (!node.IsMap()) throw InputError("each dataset must be a map (name, path, ground_truth, ...)", y.at(node, "datasets"));
  checkKeys(y, node,
            {"name", "group", "path", "ground_truth", "gt_format", "max_diff", "align", "dataset_config", "config",
             "set", "start", "duration"},
            "a dataset");
  SweepDataset d;
  d.name = y.text(node, "name");
  if (y.has(node, "group")) d.group = y.text(node, "group");
  d.path = resolve(base, y.text(node, "path"));
  if (!fs::exists(d.path)) throw InputError(fmt::format("no such dataset: {}", d.path.string()), y.at(node["path"], "path"));
  d.ground_truth = resolve(base, y.text(node, "ground_truth"));
  if (!fs::is_regular_file(d.ground_truth))
    throw InputError(fmt::format("no such ground-truth file: {}", d.ground_truth.string()),
                     y.at(node["ground_truth"], "ground_truth"));
  if (y.has(node, "gt_format")) d.gt_format = y.text(node, "gt_format");
  if (y.has(node, "max_diff")) {
    d.max_diff_s = y.number(node, "max_diff");
    if (!(d.max_diff_s > 0.0)) throw InputError("must be > 0 [s]", y.at(node["max_diff"], "max_diff"));
  }
  if (y.has(node, "align")) {
    d.align = y.text(node, "align");
    static const std::set<std::string> kAlign{"se3", "sim3", "posyaw", "none"};
    if (!kAlign.count(d.align)) throw InputError("must be se3, sim3, posyaw or none", y.at(node["align"], "align"));
  }
  if (y.has(node, "dataset_config")) {
    d.dataset_config = y.text(node, "dataset_config");
    // A file (not a name under configs/datasets) resolves beside the sweep file.
    if (d.dataset_config.find('/') != std::string::npos || fs::path(d.dataset_config).extension() == ".yaml")
      d.dataset_config = resolve(base, d.dataset_config).string();
  }
  if (y.has(node, "config"))
    for (const auto& f : textList(y, node, "config")) {
      d.config_files.push_back(resolve(base, f).string());
      if (!fs::is_regular_file(d.config_files.back()))
        throw InputError(fmt::format("no such file: {}", d.config_files.back()), y.at(node["config"], "config"));
    }
  if (y.has(node, "set")) {
    d.assignments = textList(y, node, "set");
    checkAssignments(y, node["set"], d.assignments, "set");
  }
  if (y.has(node, "start")) d.start_s = y.number(node, "start");
  if (y.has(node, "duration")) d.duration_s = y.number(node, "duration");
  if (y.has(node, "start") && d.start_s < 0) throw InputError("must be >= 0 [s]", y.at(node["start"], "start"));
  if (y.has(node, "duration") && !(d.duration_s > 0))
    throw InputError("must be > 0 [s]", y.at(node["duration"], "duration"));
  try {
    io::parseTrajectoryFormat(d.gt_format);
  } catch (const std::exception& e) {
    throw InputError(e.what(), y.at(node["gt_format"], "gt_format"));
  }
  checkCoverage(d, y, node);
  return d;
}

void checkUnique(const config::YamlFile& y, const YAML::Node& node, const std::vector<std::string>& values,
                 const std::string& key) {
  std::set<std::string> seen;
  for (const auto& v : values)
    if (!seen.insert(v).second) throw InputError(fmt::format("'{}' is listed twice", v), y.at(node, key));
}

}  // namespace

std::string RunSpec::axesJson() const {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& [k, v] : axes) j[k] = v;
  return j.dump();
}

std::vector<std::string> RunSpec::assignments(const SweepSpec& spec) const {
  std::vector<std::string> out = spec.datasets.at(dataset).assignments;
  out.insert(out.end(), spec.assignments.begin(), spec.assignments.end());
  for (const auto& [k, v] : axes) out.push_back(k + "=" + v);
  return out;
}

std::string RunSpec::configurationLabel() const {
  std::string label = frontend;
  if (loop != "none") label += " " + loop;
  for (const auto& [k, v] : axes) {
    const auto dot = k.rfind('.');
    label += fmt::format(" {}={}", dot == std::string::npos ? k : k.substr(dot + 1), v);
  }
  return label;
}

SweepSpec readSweep(const fs::path& file, const std::vector<fs::path>& extra_datasets) {
  const config::YamlFile y(file);
  const YAML::Node& root = y.root();
  if (!root.IsMap()) throw InputError("a sweep file is a map (datasets, frontends, modes, ...)", {file.string(), 1, ""});
  checkKeys(y, root,
            {"name", "datasets", "dataset_files", "frontends", "modes", "loops", "repeats", "axes", "config", "set",
             "sequential", "timeout_s", "rpe", "configs_dir", "out"},
            "the sweep file");
  SweepSpec s;
  s.file = fs::absolute(file).lexically_normal();
  const fs::path base = s.file.parent_path();
  s.name = y.has(root, "name") ? y.text(root, "name") : s.file.stem().string();
  std::set<std::string> names;
  if (y.has(root, "datasets")) {
    const YAML::Node datasets = root["datasets"];
    if (!datasets.IsSequence()) throw InputError("must be a list of datasets", y.at(datasets, "datasets"));
    for (const auto& d : datasets) {
      s.datasets.push_back(readDataset(y, d, base));
      if (!names.insert(s.datasets.back().name).second)
        throw InputError(fmt::format("two datasets are named '{}'", s.datasets.back().name), y.at(d["name"], "name"));
    }
  }
  // dataset_files (beside the sweep file), then --add-datasets.
  std::vector<fs::path> files;
  if (y.has(root, "dataset_files"))
    for (const auto& f : textList(y, root, "dataset_files")) {
      files.push_back(resolve(base, f));
      if (!fs::is_regular_file(files.back()))
        throw InputError(fmt::format("no such file: {}", files.back().string()), y.at(root["dataset_files"], "dataset_files"));
    }
  files.insert(files.end(), extra_datasets.begin(), extra_datasets.end());
  for (const auto& extra : files) {
    const config::YamlFile e(extra);
    checkKeys(e, e.root(), {"datasets"}, "a datasets file");
    const YAML::Node list = e.require(e.root(), "datasets");
    if (!list.IsSequence() || list.size() == 0)
      throw InputError("must be a non-empty list of datasets", e.at(list, "datasets"));
    for (const auto& d : list) {
      s.datasets.push_back(readDataset(e, d, fs::absolute(extra).parent_path()));
      if (!names.insert(s.datasets.back().name).second)
        throw InputError(fmt::format("a dataset named '{}' is already in the sweep", s.datasets.back().name),
                         e.at(d["name"], "name"));
    }
  }
  if (s.datasets.empty())
    throw InputError("no datasets (give `datasets:`, `dataset_files:` or --add-datasets)", {s.file.string(), 1, "datasets"});
  if (y.has(root, "frontends")) s.frontends = textList(y, root, "frontends");
  checkUnique(y, root["frontends"], s.frontends, "frontends");
  for (const auto& f : s.frontends)
    if (f.find('_') == std::string::npos)
      throw InputError(fmt::format("'{}' is not <extractor>_<tracker> (e.g. gftt_lk)", f), y.at(root["frontends"], "frontends"));
  if (y.has(root, "modes")) s.modes = textList(y, root, "modes");
  checkUnique(y, root["modes"], s.modes, "modes");
  for (const auto& m : s.modes)
    if (m != "mono" && m != "stereo")
      throw InputError(fmt::format("'{}': a mode is mono or stereo", m), y.at(root["modes"], "modes"));
  if (y.has(root, "loops")) s.loops = textList(y, root, "loops");
  checkUnique(y, root["loops"], s.loops, "loops");
  if (y.has(root, "repeats")) {
    s.repeats = y.integer(root, "repeats");
    if (s.repeats < 1 || s.repeats > 1000) throw InputError("must be in [1, 1000]", y.at(root["repeats"], "repeats"));
  }
  if (y.has(root, "axes")) {
    const YAML::Node axes = root["axes"];
    if (!axes.IsMap()) throw InputError("must be a map: option key -> list of values", y.at(axes, "axes"));
    for (const auto& kv : axes) {
      SweepAxis a;
      a.key = kv.first.as<std::string>();
      checkNotReserved(y, kv.first, a.key, a.key);
      a.values = textList(y, axes, a.key);
      checkUnique(y, kv.second, a.values, a.key);
      s.axes.push_back(std::move(a));
    }
  }
  if (y.has(root, "config"))
    for (const auto& f : textList(y, root, "config")) {
      s.config_files.push_back(resolve(base, f).string());
      if (!fs::is_regular_file(s.config_files.back()))
        throw InputError(fmt::format("no such file: {}", s.config_files.back()), y.at(root["config"], "config"));
    }
  if (y.has(root, "set")) {
    s.assignments = textList(y, root, "set");
    checkAssignments(y, root["set"], s.assignments, "set");
  }
  if (y.has(root, "sequential")) {
    try {
      s.sequential = root["sequential"].as<bool>();
    } catch (const YAML::Exception&) {
      throw InputError("must be true or false", y.at(root["sequential"], "sequential"));
    }
  }
  if (y.has(root, "timeout_s")) {
    s.timeout_s = y.number(root, "timeout_s");
    if (!(s.timeout_s > 0)) throw InputError("must be > 0 [s]", y.at(root["timeout_s"], "timeout_s"));
  }
  if (y.has(root, "rpe")) {
    const YAML::Node rpe = root["rpe"];
    if (!rpe.IsMap()) throw InputError("must be a map {delta, unit}", y.at(rpe, "rpe"));
    checkKeys(y, rpe, {"delta", "unit"}, "rpe");
    if (y.has(rpe, "delta")) s.rpe_delta = y.number(rpe, "delta");
    if (!(s.rpe_delta > 0)) throw InputError("must be > 0", y.at(rpe["delta"], "rpe.delta"));
    if (y.has(rpe, "unit")) s.rpe_unit = y.text(rpe, "unit");
    if (s.rpe_unit != "f" && s.rpe_unit != "m" && s.rpe_unit != "s")
      throw InputError("must be f, m or s", y.at(rpe["unit"], "rpe.unit"));
  }
  if (y.has(root, "configs_dir")) s.configs_dir = resolve(base, y.text(root, "configs_dir"));
  if (y.has(root, "out")) s.out_dir = resolve(base, y.text(root, "out"));
  return s;
}

std::vector<RunSpec> expandSweep(const SweepSpec& spec) {
  // Axis value combinations, last axis fastest.
  std::vector<std::vector<std::pair<std::string, std::string>>> combos{{}};
  for (const auto& axis : spec.axes) {
    std::vector<std::vector<std::pair<std::string, std::string>>> next;
    for (const auto& c : combos)
      for (const auto& v : axis.values) {
        auto e = c;
        e.emplace_back(axis.key, v);
        next.push_back(std::move(e));
      }
    combos = std::move(next);
  }
  std::vector<RunSpec> runs;
  for (int r = 0; r < spec.repeats; ++r)
    for (std::size_t d = 0; d < spec.datasets.size(); ++d)
      for (const auto& mode : spec.modes)
        for (const auto& frontend : spec.frontends)
          for (const auto& loop : spec.loops)
            for (const auto& combo : combos) {
              RunSpec run;
              run.index = runs.size();
              run.dataset = d;
              run.frontend = frontend;
              run.mode = mode;
              run.loop = loop;
              run.repeat = r;
              run.axes = combo;
              runs.push_back(std::move(run));
            }
  return runs;
}

}  // namespace dlvins::bench
