#pragma once
/// \file
/// Reading YAML with errors that name the file, the line and the key.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

#include "dlvins/core/error.h"

namespace dlvins::config {

/// A parsed YAML document plus its file name, for located errors.
class YamlFile {
 public:
  /// Parses `path`; InputError naming the file (and line, on syntax errors) otherwise.
  explicit YamlFile(const std::filesystem::path& path);

  const YAML::Node& root() const { return root_; }
  const std::string& file() const { return file_; }

  /// Location of `node` (1-based line) with `key` as the field.
  InputLocation at(const YAML::Node& node, std::string_view key) const;

  /// `parent[key]`, which must exist; InputError "missing key" naming the parent's line otherwise.
  YAML::Node require(const YAML::Node& parent, std::string_view key) const;
  bool has(const YAML::Node& parent, std::string_view key) const;

  double number(const YAML::Node& parent, std::string_view key) const;
  double number(const YAML::Node& parent, std::string_view key, double fallback) const;
  int integer(const YAML::Node& parent, std::string_view key) const;
  std::string text(const YAML::Node& parent, std::string_view key) const;
  /// A sequence of finite numbers; `expected_size` 0 accepts any length.
  std::vector<double> numbers(const YAML::Node& parent, std::string_view key, std::size_t expected_size = 0) const;
  /// `node` itself as a list of finite numbers, errors reported as `field` (e.g. "T_BS.data").
  std::vector<double> numbersAt(const YAML::Node& node, std::string_view field, std::size_t expected_size = 0) const;
  /// A 4x4 rigid transform, given as a 16-element row-major list or as {rows: 4, cols: 4, data: [...]}
  /// (EuRoC's T_BS). The rotation must be orthonormal within 1e-3, the last row (0, 0, 0, 1).
  /// Errors name the offending value's line and the full key ("T_BS.data", "T_BS.rows").
  Eigen::Matrix4d rigidTransform(const YAML::Node& parent, std::string_view key) const;

 private:

  std::string file_;
  YAML::Node root_;
};

}  // namespace dlvins::config
