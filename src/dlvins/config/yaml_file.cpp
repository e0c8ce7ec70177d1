#include "dlvins/config/yaml_file.h"

#include <cmath>

#include <Eigen/LU>

#include <fmt/format.h>

namespace dlvins::config {

YamlFile::YamlFile(const std::filesystem::path& path) : file_(path.string()) {
  if (!std::filesystem::exists(path)) throw InputError("file not found", {file_, 0, ""});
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
  return numberList(require(parent, key), key, expected_size);
}

std::vector<double> YamlFile::numberList(const YAML::Node& node, std::string_view field,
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
  const YAML::Node node = require(parent, key);
  std::vector<double> v;
  std::string field(key);
  if (node.IsMap()) {
    if (has(node, "rows") && integer(node, "rows") != 4) throw InputError("expected rows: 4", at(node, field + ".rows"));
    if (has(node, "cols") && integer(node, "cols") != 4) throw InputError("expected cols: 4", at(node, field + ".cols"));
    field += ".data";
    if (!has(node, "data")) throw InputError("missing key", at(node, field));
    v = numberList(node["data"], field, 16);
  } else {
    v = numbers(parent, key, 16);
  }
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = v[static_cast<std::size_t>(4 * r + c)];
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double orth = (R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > 1e-3 || R.determinant() < 0.0)
    throw InputError(fmt::format("rotation block is not a rotation (|R R^T - I| = {:.3g}, det = {:.4f})", orth,
                                 R.determinant()),
                     at(node, field));
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw InputError("last row must be [0, 0, 0, 1]", at(node, field));
  return T;
}

}  // namespace dlvins::config
