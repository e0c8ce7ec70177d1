#pragma once
/// \file
/// A sweep file (YAML): datasets x front-ends x modes x loop closers x axis values x repeats, each
/// cell one `dlvins run` + ATE. Parsed and checked completely before any run starts: an unknown
/// key, a dataset path that does not exist or a ground truth that does not cover the dataset's
/// images is an InputError naming the file, line and key.

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace dlvins::bench {

/// One sequence of a sweep.
struct SweepDataset {
  std::string name;                   ///< row label in the tables ("MH_01", "clip")
  std::string group = "default";      ///< tables give a median row per group of several sequences
  std::filesystem::path path;         ///< what `dlvins run --dataset` takes (absolute after parsing)
  std::filesystem::path ground_truth; ///< any format `dlvins eval` reads (absolute after parsing)
  std::string gt_format = "auto";
  double max_diff_s = 0.01;           ///< stamp association tolerance [s]
  std::string align = "se3";          ///< se3 | sim3 | posyaw | none
  std::string dataset_config = "euroc";  ///< configs/datasets/<name>.yaml, or a file
  std::vector<std::string> config_files;  ///< absolute after parsing
  std::vector<std::string> assignments;   ///< key=value for this dataset's runs
  double start_s = -1.0, duration_s = -1.0;  ///< the reader's window (`dlvins run --start/--duration`)
  /// Image span [first, last] of the run [ns], found while checking (0 when unknown, e.g. a bag
  /// without its topics' times).
  std::int64_t first_image_ns = 0, last_image_ns = 0;
};

/// An axis: an option and its values (`axes: {tracker.max_features: [160, 256]}`).
struct SweepAxis {
  std::string key;
  std::vector<std::string> values;
};

struct SweepSpec {
  std::filesystem::path file;      ///< the sweep file (absolute)
  std::string name;                ///< sweep name (default: the file's stem)
  std::vector<SweepDataset> datasets;
  std::vector<std::string> frontends{"gftt_lk"};
  std::vector<std::string> modes{"stereo"};
  std::vector<std::string> loops{"none"};  ///< loop closers; runs with one also get a loop-closed ATE
  int repeats = 1;
  std::vector<SweepAxis> axes;
  std::vector<std::string> config_files;   ///< for every run (absolute)
  std::vector<std::string> assignments;    ///< for every run, after the dataset's
  bool sequential = false;                 ///< `dlvins run --sequential`
  double timeout_s = 3600.0;               ///< per run; a run past it is killed and recorded failed
  double rpe_delta = 1.0;                  ///< RPE pair distance
  std::string rpe_unit = "s";              ///< f | m | s
  std::filesystem::path configs_dir;       ///< `--configs-dir` of the runs ("" = dlvins's default)
  std::filesystem::path out_dir;           ///< where run folders go ("" = next to the database)
};

/// One cell of the sweep.
struct RunSpec {
  std::size_t index = 0;  ///< position in expandSweep's order (stable for a given sweep file)
  std::size_t dataset = 0;  ///< into SweepSpec::datasets
  std::string frontend, mode, loop;
  int repeat = 0;
  std::vector<std::pair<std::string, std::string>> axes;  ///< axis key, value
  /// JSON object of the axis values, keys in the file's order: {"tracker.max_features": "160"}.
  std::string axesJson() const;
  /// Every `--set` of the run: dataset's, sweep's, then the axes.
  std::vector<std::string> assignments(const SweepSpec& spec) const;
  /// A label of the configuration without dataset, mode and repeat ("xfeat_lk", "gftt_lk bow max_features=160").
  std::string configurationLabel() const;
};

/// Parses and checks `file` (paths relative to the file's folder). InputError on any problem.
SweepSpec readSweep(const std::filesystem::path& file);

/// The runs in order: repeat, dataset, mode, front-end, loop, axis values (last axis fastest), so
/// that the first pass over every configuration finishes before the second repeat starts.
std::vector<RunSpec> expandSweep(const SweepSpec& spec);

}  // namespace dlvins::bench
