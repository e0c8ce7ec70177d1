#include "dlvins/camera/camera_yaml.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <system_error>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "dlvins/config/yaml_file.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"

namespace dlvins::camera {
namespace {

using config::YamlFile;

[[noreturn]] void fail(const YamlFile& yaml, const YAML::Node& at, const std::string& field,
                       const std::string& message) {
  throw InputError(message, yaml.at(at, field));
}

/// `parent[key]`: a list of `min_count`..`max_count` finite numbers.
std::vector<double> numbersIn(const YamlFile& yaml, const YAML::Node& parent, const std::string& key,
                              std::size_t min_count, std::size_t max_count) {
  std::vector<double> values = yaml.numbers(parent, key);
  if (values.size() < min_count || values.size() > max_count) {
    const std::string expected =
        min_count == max_count ? fmt::format("{}", min_count) : fmt::format("{} to {}", min_count, max_count);
    fail(yaml, parent[key], key, fmt::format("expected {} numbers, found {}", expected, values.size()));
  }
  return values;
}

SE3 transformIn(const YamlFile& yaml, const YAML::Node& parent, const std::string& key) {
  return SE3::fromMatrix(yaml.rigidTransform(parent, key));
}

double rateIn(const YamlFile& yaml, const YAML::Node& root) {
  const double rate = yaml.number(root, "rate_hz", 0.0);
  if (rate < 0.0) fail(yaml, root["rate_hz"], "rate_hz", fmt::format("must be >= 0, got {}", rate));
  return rate;
}

/// Builds the model; errors of the model's own checks are re-thrown at the line of the key that
/// carries the offending value (`where_for` maps makeCameraModel's field to a YAML node + key).
template <typename Locate>
std::shared_ptr<const CameraModel> makeModelAt(const YamlFile& yaml, const std::string& name, int width, int height,
                                               const std::vector<double>& parameters, Locate where_for) {
  try {
    return makeCameraModel(name, width, height, parameters);
  } catch (const InputError& e) {
    const auto [node, key] = where_for(e.where().field);
    fail(yaml, node, key, e.detail());
  }
}

CameraCalibration loadEuroc(const YamlFile& yaml, const std::filesystem::path& path) {
  const YAML::Node& root = yaml.root();
  if (yaml.has(root, "sensor_type")) {
    const std::string value = yaml.text(root, "sensor_type");
    if (value != "camera")
      fail(yaml, root["sensor_type"], "sensor_type", fmt::format("expected 'camera', got '{}'", value));
  }
  const std::string camera_model = yaml.text(root, "camera_model");
  if (camera_model != "pinhole" && camera_model != "omni")
    fail(yaml, root["camera_model"], "camera_model",
         fmt::format("unsupported camera_model '{}' (supported: pinhole, omni)", camera_model));
  const bool omni = camera_model == "omni";

  const std::string distortion = yaml.text(root, "distortion_model");
  const bool radtan = distortion == "radial-tangential" || distortion == "radtan";
  const bool equidistant = distortion == "equidistant" && !omni;
  const bool none = distortion == "none";
  if (!radtan && !equidistant && !none)
    fail(yaml, root["distortion_model"], "distortion_model",
         fmt::format("unsupported distortion_model '{}' for camera_model '{}' (supported: radial-tangential, "
                     "radtan, none{})",
                     distortion, camera_model, omni ? "" : ", equidistant"));

  const std::vector<double> resolution = numbersIn(yaml, root, "resolution", 2, 2);
  std::array<int, 2> size{};
  for (std::size_t i = 0; i < 2; ++i) {
    if (resolution[i] != std::floor(resolution[i]) || std::abs(resolution[i]) > std::numeric_limits<int>::max())
      fail(yaml, root["resolution"], "resolution", fmt::format("expected an integer, got {}", resolution[i]));
    size[i] = static_cast<int>(resolution[i]);
  }

  const std::size_t n_intrinsics = omni ? 5 : 4;
  std::vector<double> parameters = numbersIn(yaml, root, "intrinsics", n_intrinsics, n_intrinsics);
  std::vector<double> coefficients(4, 0.0);
  if (none) {
    if (yaml.has(root, "distortion_coefficients"))  // Kalibr writes [] for "none"
      (void)numbersIn(yaml, root, "distortion_coefficients", 0, 0);
  } else {
    // Radial-tangential k1 k2 p1 p2 (Kalibr / EuRoC), or OpenCV's k1 k2 p1 p2 k3 for pinhole.
    coefficients = numbersIn(yaml, root, "distortion_coefficients", 4, radtan && !omni ? 5 : 4);
  }
  parameters.insert(parameters.end(), coefficients.begin(), coefficients.end());

  CameraCalibration calibration;
  calibration.name = path.parent_path().filename().string();
  const std::string model = omni ? "mei" : (equidistant ? "equidistant" : "pinhole-radtan");
  calibration.model = makeModelAt(yaml, model, size[0], size[1], parameters, [&](const std::string& field) {
    if (field == "width" || field == "height") return std::pair{root["resolution"], std::string("resolution")};
    return std::pair{root["intrinsics"], std::string("intrinsics")};
  });
  calibration.T_B_C = transformIn(yaml, root, "T_BS");
  calibration.rate_hz = rateIn(yaml, root);
  return calibration;
}

CameraCalibration loadDlvins(const YamlFile& yaml, const std::filesystem::path& path) {
  const YAML::Node& root = yaml.root();
  static constexpr std::array<std::string_view, 7> kKeys{"model", "width", "height", "parameters",
                                                         "T_B_C", "name",  "rate_hz"};
  for (const auto& entry : root) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : std::string("?");
    if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end())
      fail(yaml, entry.first, key,
           fmt::format("unknown key '{}' (known: {})", key, fmt::join(kKeys.begin(), kKeys.end(), ", ")));
  }
  const std::string model = yaml.text(root, "model");
  const int width = yaml.integer(root, "width");
  const int height = yaml.integer(root, "height");
  const std::vector<double> parameters = yaml.numbers(root, "parameters");

  CameraCalibration calibration;
  calibration.model = makeModelAt(yaml, model, width, height, parameters, [&](const std::string& field) {
    const std::string key = field == "model" || field == "width" || field == "height" ? field : "parameters";
    return std::pair{root[key], key};
  });
  calibration.T_B_C = transformIn(yaml, root, "T_B_C");
  calibration.name = yaml.has(root, "name") ? yaml.text(root, "name") : path.stem().string();
  calibration.rate_hz = rateIn(yaml, root);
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

const CameraModel& requireModel(const CameraCalibration& calibration, const std::filesystem::path& path) {
  if (!calibration.model) throw InputError("calibration has no camera model", {path.string(), 0, "model"});
  return *calibration.model;
}

}  // namespace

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

CameraCalibration loadCameraYaml(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw InputError("not a regular file", {path.string(), 0, ""});
  const YamlFile yaml(path);  // InputError naming the file when it is missing, unreadable or not a map
  try {
    if (yaml.has(yaml.root(), "model")) return loadDlvins(yaml, path);
    if (yaml.has(yaml.root(), "camera_model")) return loadEuroc(yaml, path);
  } catch (const YAML::Exception& e) {  // the readers check types first; this is a safety net
    throw InputError(fmt::format("malformed YAML: {}", e.msg), {yaml.file(), e.mark.line + 1, ""});
  }
  fail(yaml, yaml.root(), "model",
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
  writeFileAtomically(path, text);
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
  text +=
      fmt::format("distortion_model: {}\n", model.modelName() == "equidistant" ? "equidistant" : "radial-tangential");
  text += fmt::format("distortion_coefficients: {}\n\n", formatList(coefficients));
  writeFileAtomically(path, text);
}

}  // namespace dlvins::camera
