#include "dlvins/camera/camera_yaml.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "dlvins/core/error.h"

namespace dlvins::camera {
namespace {

/// Rotation blocks whose R^T R differs from I by more than this are not rotations.
constexpr double kOrthonormalTolerance = 1e-3;
/// The bottom row of a homogeneous transform must be (0, 0, 0, 1) within this.
constexpr double kBottomRowTolerance = 1e-9;

/// One parsed file, for error messages.
struct Document {
  std::string file;
  YAML::Node root;
};

int lineOf(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  return mark.line >= 0 ? mark.line + 1 : 0;
}

[[noreturn]] void fail(const Document& doc, const YAML::Node& at, const std::string& field,
                       const std::string& message) {
  throw InputError(message, {doc.file, lineOf(at), field});
}

/// What a node holds, for "expected X, got Y" messages.
std::string describe(const YAML::Node& node) {
  if (node.IsScalar()) return fmt::format("'{}'", node.Scalar());
  if (node.IsSequence()) return "a sequence";
  if (node.IsMap()) return "a map";
  return "nothing";
}

YAML::Node require(const Document& doc, const YAML::Node& map, const std::string& key, const std::string& field) {
  const YAML::Node& const_map = map;
  YAML::Node value = const_map[key];
  if (!value.IsDefined()) fail(doc, map, field, fmt::format("missing key '{}'", key));
  return value;
}

YAML::Node optional(const YAML::Node& map, const std::string& key) {
  const YAML::Node& const_map = map;
  return const_map[key];
}

double readDouble(const Document& doc, const YAML::Node& node, const std::string& field) {
  if (node.IsScalar()) {
    try {
      const double value = node.as<double>();
      if (std::isfinite(value)) return value;
    } catch (const YAML::Exception&) {
    }
  }
  fail(doc, node, field, fmt::format("expected a finite number, got {}", describe(node)));
}

int readInt(const Document& doc, const YAML::Node& node, const std::string& field) {
  if (node.IsScalar()) {
    try {
      return node.as<int>();
    } catch (const YAML::Exception&) {
    }
  }
  fail(doc, node, field, fmt::format("expected an integer, got {}", describe(node)));
}

std::string readString(const Document& doc, const YAML::Node& node, const std::string& field) {
  if (!node.IsScalar()) fail(doc, node, field, fmt::format("expected a string, got {}", describe(node)));
  return node.Scalar();
}

/// A sequence of `min_count`..`max_count` finite numbers.
std::vector<double> readDoubles(const Document& doc, const YAML::Node& node, const std::string& field,
                                std::size_t min_count, std::size_t max_count) {
  if (!node.IsSequence()) fail(doc, node, field, fmt::format("expected a sequence of numbers, got {}", describe(node)));
  if (node.size() < min_count || node.size() > max_count) {
    const std::string expected =
        min_count == max_count ? fmt::format("{}", min_count) : fmt::format("{} to {}", min_count, max_count);
    fail(doc, node, field, fmt::format("expected {} numbers, got {}", expected, node.size()));
  }
  std::vector<double> values;
  for (const auto& element : node) values.push_back(readDouble(doc, element, field));
  return values;
}

/// A rigid transform from 16 row-major values; rejects non-rigid matrices.
SE3 readTransform(const Document& doc, const YAML::Node& node, const std::string& field) {
  const std::vector<double> v = readDoubles(doc, node, field, 16, 16);
  const Eigen::Matrix4d T = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(v.data());
  if ((T.bottomRows<1>() - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kBottomRowTolerance)
    fail(doc, node, field, "bottom row of the transform must be [0, 0, 0, 1]");
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double error = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (error > kOrthonormalTolerance || R.determinant() <= 0.0)
    fail(doc, node, field,
         fmt::format("rotation block is not a rotation (max |R^T R - I| = {:.3g}, det = {:.6g}; tolerance {})",
                     error, R.determinant(), kOrthonormalTolerance));
  return SE3::fromMatrix(T);
}

double readRate(const Document& doc, const YAML::Node& map) {
  const YAML::Node node = optional(map, "rate_hz");
  if (!node.IsDefined()) return 0.0;
  const double rate = readDouble(doc, node, "rate_hz");
  if (rate < 0.0) fail(doc, node, "rate_hz", fmt::format("must be >= 0, got {}", rate));
  return rate;
}

/// Builds the model; errors of the model's own checks are re-thrown at the line of the key that
/// carries the offending value (`where_for` maps makeCameraModel's field to a YAML node + key).
template <typename Locate>
std::shared_ptr<const CameraModel> makeModelAt(const Document& doc, const std::string& name, int width, int height,
                                               const std::vector<double>& parameters, Locate where_for) {
  try {
    return makeCameraModel(name, width, height, parameters);
  } catch (const InputError& e) {
    const auto [node, key] = where_for(e.where().field);
    fail(doc, node, key, e.detail());
  }
}

CameraCalibration loadEuroc(const Document& doc, const std::filesystem::path& path) {
  const YAML::Node& root = doc.root;
  if (const YAML::Node type = optional(root, "sensor_type"); type.IsDefined()) {
    const std::string value = readString(doc, type, "sensor_type");
    if (value != "camera") fail(doc, type, "sensor_type", fmt::format("expected 'camera', got '{}'", value));
  }
  const YAML::Node camera_node = require(doc, root, "camera_model", "camera_model");
  const std::string camera_model = readString(doc, camera_node, "camera_model");
  if (camera_model != "pinhole" && camera_model != "omni")
    fail(doc, camera_node, "camera_model",
         fmt::format("unsupported camera_model '{}' (supported: pinhole, omni)", camera_model));
  const bool omni = camera_model == "omni";

  const YAML::Node distortion_node = require(doc, root, "distortion_model", "distortion_model");
  const std::string distortion = readString(doc, distortion_node, "distortion_model");
  const bool radtan = distortion == "radial-tangential" || distortion == "radtan";
  const bool equidistant = distortion == "equidistant" && !omni;
  const bool none = distortion == "none";
  if (!radtan && !equidistant && !none)
    fail(doc, distortion_node, "distortion_model",
         fmt::format("unsupported distortion_model '{}' for camera_model '{}' (supported: radial-tangential, "
                     "radtan, none{})",
                     distortion, camera_model, omni ? "" : ", equidistant"));

  const YAML::Node resolution_node = require(doc, root, "resolution", "resolution");
  const std::vector<double> resolution = readDoubles(doc, resolution_node, "resolution", 2, 2);
  std::array<int, 2> size{};
  for (std::size_t i = 0; i < 2; ++i) size[i] = readInt(doc, resolution_node[i], "resolution");

  const YAML::Node intrinsics_node = require(doc, root, "intrinsics", "intrinsics");
  const std::size_t n_intrinsics = omni ? 5 : 4;
  std::vector<double> parameters = readDoubles(doc, intrinsics_node, "intrinsics", n_intrinsics, n_intrinsics);

  const YAML::Node coefficients_node = none ? optional(root, "distortion_coefficients")
                                            : require(doc, root, "distortion_coefficients", "distortion_coefficients");
  std::vector<double> coefficients;
  if (none) {
    if (coefficients_node.IsDefined() && !coefficients_node.IsNull())
      coefficients = readDoubles(doc, coefficients_node, "distortion_coefficients", 0, 0);
    coefficients.assign(4, 0.0);
  } else {
    // Radial-tangential k1 k2 p1 p2 (Kalibr / EuRoC), or OpenCV's k1 k2 p1 p2 k3 for pinhole.
    coefficients = readDoubles(doc, coefficients_node, "distortion_coefficients", 4, radtan && !omni ? 5 : 4);
  }
  parameters.insert(parameters.end(), coefficients.begin(), coefficients.end());

  CameraCalibration calibration;
  calibration.name = path.parent_path().filename().string();
  const std::string model = omni ? "mei" : (equidistant ? "equidistant" : "pinhole-radtan");
  calibration.model = makeModelAt(doc, model, size[0], size[1], parameters, [&](const std::string& field) {
    if (field == "width" || field == "height") return std::pair{resolution_node, std::string("resolution")};
    return std::pair{intrinsics_node, std::string("intrinsics")};
  });

  const YAML::Node T_BS = require(doc, root, "T_BS", "T_BS");
  if (!T_BS.IsMap()) fail(doc, T_BS, "T_BS", fmt::format("expected a map with cols, rows, data; got {}", describe(T_BS)));
  for (const char* key : {"cols", "rows"}) {
    const YAML::Node node = require(doc, T_BS, key, fmt::format("T_BS.{}", key));
    const int value = readInt(doc, node, fmt::format("T_BS.{}", key));
    if (value != 4) fail(doc, node, fmt::format("T_BS.{}", key), fmt::format("expected 4, got {}", value));
  }
  calibration.T_B_C = readTransform(doc, require(doc, T_BS, "data", "T_BS.data"), "T_BS.data");
  calibration.rate_hz = readRate(doc, root);
  return calibration;
}

CameraCalibration loadDlvins(const Document& doc, const std::filesystem::path& path) {
  const YAML::Node& root = doc.root;
  static constexpr std::array<std::string_view, 7> kKeys{"model",  "width", "height", "parameters",
                                                         "T_B_C", "name",  "rate_hz"};
  for (const auto& entry : root) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : std::string("?");
    if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end())
      fail(doc, entry.first, key,
           fmt::format("unknown key '{}' (known: {})", key, fmt::join(kKeys.begin(), kKeys.end(), ", ")));
  }
  const YAML::Node model_node = require(doc, root, "model", "model");
  const std::string model = readString(doc, model_node, "model");
  const YAML::Node width_node = require(doc, root, "width", "width");
  const int width = readInt(doc, width_node, "width");
  const YAML::Node height_node = require(doc, root, "height", "height");
  const int height = readInt(doc, height_node, "height");
  const YAML::Node parameters_node = require(doc, root, "parameters", "parameters");
  const std::vector<double> parameters = readDoubles(doc, parameters_node, "parameters", 0, 64);

  CameraCalibration calibration;
  calibration.model = makeModelAt(doc, model, width, height, parameters, [&](const std::string& field) {
    if (field == "model") return std::pair{model_node, std::string("model")};
    if (field == "width") return std::pair{width_node, std::string("width")};
    if (field == "height") return std::pair{height_node, std::string("height")};
    return std::pair{parameters_node, std::string("parameters")};
  });
  calibration.T_B_C = readTransform(doc, require(doc, root, "T_B_C", "T_B_C"), "T_B_C");
  const YAML::Node name_node = optional(root, "name");
  calibration.name = name_node.IsDefined() ? readString(doc, name_node, "name") : path.stem().string();
  calibration.rate_hz = readRate(doc, root);
  return calibration;
}

/// Shortest text that reads back as exactly `value`, always with a '.' so that YAML 1.1 readers
/// (PyYAML in Kalibr) see a float, not an int or a string ("1e-05" is a string there).
std::string formatDouble(double value) {
  std::string text = fmt::format("{}", value);
  if (text.find_first_of(".na") != std::string::npos) return text;  // has a dot, or nan / inf
  const auto e = text.find('e');
  if (e == std::string::npos) return text + ".0";
  return text.insert(e, ".0");
}

/// The rate as EuRoC writes it: an integer when it is one ("20"), else a float.
std::string formatRate(double rate) {
  return rate == std::floor(rate) && std::abs(rate) < 1e9 ? fmt::format("{}", static_cast<long long>(rate))
                                                          : formatDouble(rate);
}

std::string formatList(const std::vector<double>& values) {
  std::vector<std::string> texts;
  for (const double v : values) texts.push_back(formatDouble(v));
  return fmt::format("[{}]", fmt::join(texts, ", "));
}

/// A string as one YAML scalar, quoted only when it has to be.
std::string formatString(const std::string& text) {
  YAML::Emitter out;
  out << text;
  return out.c_str();
}

/// The 16 values of `T` row-major in EuRoC's layout: four per line, aligned under `indent`
/// columns, negative first values pulled one column left so the digits line up.
std::string formatMatrixRows(const Eigen::Matrix4d& T, std::size_t indent) {
  std::string out = "[";
  for (int r = 0; r < 4; ++r) {
    if (r > 0) out += std::string(std::signbit(T(r, 0)) ? indent - 1 : indent, ' ');
    for (int c = 0; c < 4; ++c) {
      out += formatDouble(T(r, c));
      out += c < 3 ? ", " : (r < 3 ? ",\n" : "]");
    }
  }
  return out;
}

void writeText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw InputError("cannot write camera calibration file", {path.string(), 0, ""});
}

const CameraModel& requireModel(const CameraCalibration& calibration, const std::filesystem::path& path) {
  if (!calibration.model) throw InputError("calibration has no camera model", {path.string(), 0, "model"});
  return *calibration.model;
}

}  // namespace

CameraCalibration loadCameraYaml(const std::filesystem::path& path) {
  Document doc{path.string(), {}};
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError("camera calibration file does not exist or is not a regular file", {doc.file, 0, ""});
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw InputError("cannot read camera calibration file", {doc.file, 0, ""});
  try {
    doc.root = YAML::Load(text.str());
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("YAML syntax error: {}", e.msg), {doc.file, e.mark.line + 1, ""});
  }
  if (!doc.root.IsMap())
    throw InputError("expected a YAML map (EuRoC sensor.yaml or dlvins camera YAML)", {doc.file, lineOf(doc.root), ""});
  try {
    if (optional(doc.root, "model").IsDefined()) return loadDlvins(doc, path);
    if (optional(doc.root, "camera_model").IsDefined()) return loadEuroc(doc, path);
  } catch (const YAML::Exception& e) {  // the loaders check types first; this is a safety net
    throw InputError(fmt::format("malformed YAML: {}", e.msg), {doc.file, e.mark.line + 1, ""});
  }
  fail(doc, doc.root, "model",
       "neither 'model' (dlvins camera YAML) nor 'camera_model' (EuRoC sensor.yaml) is present");
}

void saveCameraYaml(const CameraCalibration& calibration, const std::filesystem::path& path) {
  const CameraModel& model = requireModel(calibration, path);
  const std::string order = model.modelName() == "mei"           ? "xi, fx, fy, cx, cy, k1, k2, p1, p2"
                            : model.modelName() == "equidistant" ? "fx, fy, cx, cy, k1, k2, k3, k4"
                                                                 : "fx, fy, cx, cy, k1, k2, p1, p2 [, k3]";
  std::string text;
  text += "# dlvins camera calibration. T_B_C (row-major 4x4) maps points in the camera frame into the body frame.\n";
  text += fmt::format("name: {}\n", formatString(calibration.name));
  text += fmt::format("model: {}\n", model.modelName());
  text += fmt::format("width: {}\n", model.width());
  text += fmt::format("height: {}\n", model.height());
  text += fmt::format("parameters: {}  # {}\n", formatList(model.parameters()), order);
  text += fmt::format("T_B_C: {}\n", formatMatrixRows(calibration.T_B_C.matrix(), 8));
  text += fmt::format("rate_hz: {}\n", formatRate(calibration.rate_hz));
  writeText(path, text);
}

void saveEurocSensorYaml(const CameraCalibration& calibration, const std::filesystem::path& path,
                         const std::string& comment) {
  const CameraModel& model = requireModel(calibration, path);
  const std::vector<double> p = model.parameters();
  const bool mei = model.modelName() == "mei";
  const std::size_t n_intrinsics = mei ? 5 : 4;
  const std::vector<double> intrinsics(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(n_intrinsics));
  const std::vector<double> coefficients(p.begin() + static_cast<std::ptrdiff_t>(n_intrinsics), p.end());

  // Same keys, order, comments and layout as the EuRoC MAV dataset's cam0/sensor.yaml.
  std::string text;
  text += "# General sensor definitions.\n";
  text += "sensor_type: camera\n";
  text += fmt::format("comment: {}\n", formatString(comment.empty() ? calibration.name : comment));
  text += "\n# Sensor extrinsics wrt. the body-frame.\n";
  text += "T_BS:\n  cols: 4\n  rows: 4\n";
  text += fmt::format("  data: {}\n", formatMatrixRows(calibration.T_B_C.matrix(), 9));
  text += "\n# Camera specific definitions.\n";
  text += fmt::format("rate_hz: {}\n", formatRate(calibration.rate_hz));
  text += fmt::format("resolution: [{}, {}]\n", model.width(), model.height());
  text += fmt::format("camera_model: {}\n", mei ? "omni" : "pinhole");
  text += fmt::format("intrinsics: {} {}\n", formatList(intrinsics), mei ? "#xi, fu, fv, cu, cv" : "#fu, fv, cu, cv");
  text += fmt::format("distortion_model: {}\n",
                      model.modelName() == "equidistant" ? "equidistant" : "radial-tangential");
  text += fmt::format("distortion_coefficients: {}\n\n", formatList(coefficients));
  writeText(path, text);
}

}  // namespace dlvins::camera
