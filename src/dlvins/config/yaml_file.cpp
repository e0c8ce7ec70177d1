#include "dlvins/config/yaml_file.h"

#include <cmath>

#include <Eigen/LU>

#include <fmt/format.h>

namespace dlvins::config {

YamlFile::YamlFile(const std::filesystem::path& path) : file_(path.string()) {
  if (!std::filesystem::exists(path)) throw InputError("file not found", {file_, 0, ""});
  if (std::filesystem::is_directory(path)) throw InputError("is a directory, expected a YAML file", {file_, 0, ""});
  try {
    root_ = YAML::LoadFile(file_);
  } catch (const YAML::ParserException& e) {
    throw InputError("YAML syntax error: " + e.msg, {file_, e.mark.line + 1, ""});
  } catch (const YAML::Exception& e) {
    throw InputError(std::string("cannot read YAML: ") + e.what(), {file_, 0, ""});
  }
  if (!root_.IsMap()) throw InputError("expected a YAML mapping at the top level", {file_, 1, ""});
}

InputLocation YamlFile::at(const YAML::Node& node, std::string_view key) const {
  const int line = node.IsDefined() && node.Mark().line >= 0 ? node.Mark().line + 1 : 0;
  return {file_, line, std::string(key)};
}

bool YamlFile::has(const YAML::Node& parent, std::string_view key) const {
  return parent.IsMap() && parent[std::string(key)].IsDefined() && !parent[std::string(key)].IsNull();
}

YAML::Node YamlFile::require(const YAML::Node& parent, std::string_view key) const {
  if (!has(parent, key)) throw InputError("missing key", at(parent, key));
  return parent[std::string(key)];
}

double YamlFile::number(const YAML::Node& parent, std::string_view key) const {
  const YAML::Node node = require(parent, key);
  double value = 0.0;
  if (!node.IsScalar() || !YAML::convert<double>::decode(node, value))
    throw InputError("expected a number", at(node, key));
  if (!std::isfinite(value)) throw InputError("value is not finite", at(node, key));
  return value;
}

double YamlFile::number(const YAML::Node& parent, std::string_view key, double fallback) const {
  return has(parent, key) ? number(parent, key) : fallback;
}

int YamlFile::integer(const YAML::Node& parent, std::string_view key) const {
  const YAML::Node node = require(parent, key);
  int value = 0;
  if (!node.IsScalar() || !YAML::convert<int>::decode(node, value))
    throw InputError("expected an integer", at(node, key));
  return value;
}

std::string YamlFile::text(const YAML::Node& parent, std::string_view key) const {
  const YAML::Node node = require(parent, key);
  if (!node.IsScalar()) throw InputError("expected a string", at(node, key));
  return node.Scalar();
}

std::vector<double> YamlFile::numbers(const YAML::Node& parent, std::string_view key, std::size_t expected_size) const {
  return numbersAt(require(parent, key), key, expected_size);
}

std::vector<double> YamlFile::numbersAt(const YAML::Node& node, std::string_view field,
                                         std::size_t expected_size) const {
  if (!node.IsSequence()) throw InputError("expected a list of numbers", at(node, field));
  std::vector<double> out;
  for (std::size_t i = 0; i < node.size(); ++i) {
    double v = 0.0;
    if (!node[i].IsScalar() || !YAML::convert<double>::decode(node[i], v))
      throw InputError(fmt::format("element {} is not a number", i), at(node[i], field));
    if (!std::isfinite(v)) throw InputError(fmt::format("element {} is not finite", i), at(node[i], field));
    out.push_back(v);
  }
  if (expected_size != 0 && out.size() != expected_size)
    throw InputError(fmt::format("expected {} numbers, found {}", expected_size, out.size()), at(node, field));
  return out;
}

Eigen::Matrix4d YamlFile::rigidTransform(const YAML::Node& parent, std::string_view key) const {
  YAML::Node data = require(parent, key);
  std::string field(key);
  if (data.IsMap()) {
    for (const char* size_key : {"cols", "rows"}) {
      const std::string size_field = fmt::format("{}.{}", key, size_key);
      if (!has(data, size_key)) throw InputError(fmt::format("missing key '{}'", size_key), at(data, size_field));
      const int value = integer(data, size_key);
      if (value != 4) throw InputError(fmt::format("expected 4, got {}", value), at(data[size_key], size_field));
    }
    field += ".data";
    if (!has(data, "data")) throw InputError("missing key 'data'", at(data, field));
    data = data["data"];
  }
  const std::vector<double> v = numbersAt(data, field, 16);
  const Eigen::Matrix4d T = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(v.data());
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > 1e-3 || R.determinant() <= 0.0)
    throw InputError(fmt::format("rotation block is not a rotation (|R^T R - I| = {:.3g}, det = {:.4f}; tolerance "
                                 "1e-3)",
                                 orth, R.determinant()),
                     at(data, field));
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw InputError("last row must be [0, 0, 0, 1]", at(data, field));
  return T;
}

}  // namespace dlvins::config
