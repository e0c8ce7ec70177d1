// Camera calibration files: the real EuRoC sensor.yaml files, save / load round trips in both
// formats, the EuRoC layout, and errors that name the file, the line and the key.

#include <cctype>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "dlvins/camera/camera_model.h"
#include "dlvins/camera/camera_yaml.h"
#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "support/test_paths.h"

namespace dlvins::camera {
namespace {

using dlvins::testing::makeTempDir;
using dlvins::testing::sharedDir;
using dlvins::testing::writeFile;

std::filesystem::path eurocSensorYaml(const std::string& cam) {
  return sharedDir() / "data" / "euroc_MH_01_easy_clip" / "mav0" / cam / "sensor.yaml";
}

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// Splits `text` into numbers (-?digits[.digits][e[+-]digits]) and the text between them: the
/// layout with every number replaced by "N", and the numbers themselves.
std::pair<std::string, std::vector<std::string>> maskNumbers(const std::string& text) {
  const auto digit = [&](std::size_t i) {
    return i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]));
  };
  std::string masked;
  std::vector<std::string> numbers;
  for (std::size_t i = 0; i < text.size();) {
    if (!digit(i) && !(text[i] == '-' && digit(i + 1))) {
      masked += text[i++];
      continue;
    }
    const std::size_t start = i;
    if (text[i] == '-') ++i;
    while (digit(i)) ++i;
    if (i < text.size() && text[i] == '.')
      for (++i; digit(i);) ++i;
    if (i < text.size() && text[i] == 'e') {
      std::size_t j = i + 1;
      if (j < text.size() && (text[j] == '-' || text[j] == '+')) ++j;
      if (digit(j)) {
        i = j;
        while (digit(i)) ++i;
      }
    }
    numbers.push_back(text.substr(start, i - start));
    masked += 'N';
  }
  return {masked, numbers};
}

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

/// The values of the EuRoC files, typed in from the dataset (independent of the loader).
const std::vector<double> kCam0Intrinsics{458.654,     457.296,    367.215,    248.375,
                                          -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
const double kCam0T_BS[16] = {0.0148655429818,
                              -0.999880929698,
                              0.00414029679422,
                              -0.0216401454975,
                              0.999557249008,
                              0.0149672133247,
                              0.025715529948,
                              -0.064676986768,
                              -0.0257744366974,
                              0.00375618835797,
                              0.999660727178,
                              0.00981073058949,
                              0.0,
                              0.0,
                              0.0,
                              1.0};
const std::vector<double> kCam1Intrinsics{457.587,     456.134,    379.999,     255.238,
                                          -0.28368365, 0.07451284, -0.00010473, -3.55590700e-05};
const double kCam1T_BS[16] = {0.0125552670891,
                              -0.999755099723,
                              0.0182237714554,
                              -0.0198435579556,
                              0.999598781151,
                              0.0130119051815,
                              0.0251588363115,
                              0.0453689425024,
                              -0.0253898008918,
                              0.0179005838253,
                              0.999517347078,
                              0.00786212447038,
                              0.0,
                              0.0,
                              0.0,
                              1.0};

Eigen::Matrix4d rowMajor(const double (&v)[16]) {
  return Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(v);
}

TEST(CameraYaml, LoadsTheRealEurocCam0AndCam1) {
  DLVINS_REQUIRE_SHARED();
  const CameraCalibration cam0 = loadCameraYaml(eurocSensorYaml("cam0"));
  const CameraCalibration cam1 = loadCameraYaml(eurocSensorYaml("cam1"));
  const struct {
    const CameraCalibration& cal;
    const std::vector<double>& intrinsics;
    Eigen::Matrix4d T_BS;
    std::string name;
  } expected[] = {{cam0, kCam0Intrinsics, rowMajor(kCam0T_BS), "cam0"},
                  {cam1, kCam1Intrinsics, rowMajor(kCam1T_BS), "cam1"}};
  for (const auto& e : expected) {
    SCOPED_TRACE(e.name);
    ASSERT_NE(e.cal.model, nullptr);
    EXPECT_EQ(e.cal.name, e.name);
    EXPECT_EQ(e.cal.model->modelName(), "pinhole-radtan");
    EXPECT_EQ(e.cal.model->width(), 752);
    EXPECT_EQ(e.cal.model->height(), 480);
    EXPECT_EQ(e.cal.model->parameters(), e.intrinsics);  // exact: same decimal text, same doubles
    EXPECT_EQ(e.cal.rate_hz, 20.0);
    // The file's rotation is orthonormal to ~1e-12 (12 digits); the loader re-orthonormalizes it.
    const double T_error = (e.cal.T_B_C.matrix() - e.T_BS).cwiseAbs().maxCoeff();
    std::cout << "[  METRIC  ] euroc_" << e.name << "_T_BS_max_abs_difference = " << T_error << "\n";
    EXPECT_LT(T_error, 1e-11) << e.cal.T_B_C.matrix();
    EXPECT_EQ(e.cal.T_B_C.translation(), Eigen::Vector3d(e.T_BS.topRightCorner<3, 1>()));
  }
  // Stereo baseline of the VI-Sensor: about 11 cm, almost purely along x of cam0.
  const SE3 T_C0_C1 = cam0.T_B_C.inverse() * cam1.T_B_C;
  const Eigen::Vector3d independent = (rowMajor(kCam0T_BS).inverse() * rowMajor(kCam1T_BS)).topRightCorner<3, 1>();
  std::cout << "[  METRIC  ] euroc_stereo_baseline_m = " << T_C0_C1.translation().norm() << "\n";
  EXPECT_NEAR(T_C0_C1.translation().norm(), 0.110, 0.001);
  EXPECT_NEAR((T_C0_C1.translation() - independent).norm(), 0.0, 1e-9);
  EXPECT_GT(std::abs(T_C0_C1.translation().x()), 0.99 * T_C0_C1.translation().norm());
}

TEST(CameraYaml, EurocWriterReproducesTheRealFileLayout) {
  DLVINS_REQUIRE_SHARED();
  const CameraCalibration cam0 = loadCameraYaml(eurocSensorYaml("cam0"));
  const auto dir = makeTempDir("camera_yaml");
  const auto path = dir / "cam0" / "sensor.yaml";
  std::filesystem::create_directories(path.parent_path());
  saveEurocSensorYaml(cam0, path, "VI-Sensor cam0 (MT9M034)");
  // Same lines once the numbers are masked: same keys, order, comments, wrapping and alignment.
  const auto masked = [](const std::string& text) { return splitLines(maskNumbers(text).first); };
  const std::string real = readText(eurocSensorYaml("cam0"));
  const std::string ours = readText(path);
  EXPECT_EQ(masked(ours), masked(real)) << ours;
  // Non-rotation numbers are written exactly as in the dataset (shortest round-trip text).
  EXPECT_NE(ours.find("intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv\n"), std::string::npos);
  EXPECT_NE(ours.find("distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\n"),
            std::string::npos);
  EXPECT_NE(ours.find("rate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\n"), std::string::npos);
  // Reading it back gives the same calibration.
  const CameraCalibration again = loadCameraYaml(path);
  EXPECT_EQ(again.model->parameters(), cam0.model->parameters());
  EXPECT_LT((again.T_B_C.matrix() - cam0.T_B_C.matrix()).cwiseAbs().maxCoeff(), 1e-15);
}

/// Calibrations of all three models with a generic body-camera pose.
std::vector<CameraCalibration> sampleCalibrations() {
  const SE3 T_B_C(so3::expQuat(Eigen::Vector3d(0.3, -1.2, 2.1)), Eigen::Vector3d(0.0216, -0.0647, 0.0098));
  std::vector<CameraCalibration> out;
  const auto add = [&](const std::string& model, int w, int h, std::vector<double> p, double rate) {
    out.push_back({"cam1", makeCameraModel(model, w, h, p), T_B_C, rate});
  };
  add("pinhole-radtan", 752, 480, kCam0Intrinsics, 20.0);
  add("pinhole-radtan", 640, 480, {500.1, 499.9, 320.3, 239.7, -0.1, 0.02, 1e-5, -2e-5, 0.001}, 30.5);
  add("equidistant", 512, 512, {190.978, 190.973, 254.932, 256.897, 0.00348239, 0.000715035, -0.00205324, 0.000202937},
      20.0);
  add("mei", 752, 480, {1.5, 750.0, 750.0, 376.0, 240.0, -0.05, 0.01, 0.0003, -0.0002}, 0.0);
  return out;
}

void expectSameCalibration(const CameraCalibration& a, const CameraCalibration& b) {
  ASSERT_NE(b.model, nullptr);
  EXPECT_EQ(b.model->modelName(), a.model->modelName());
  EXPECT_EQ(b.model->width(), a.model->width());
  EXPECT_EQ(b.model->height(), a.model->height());
  EXPECT_EQ(b.model->parameters(), a.model->parameters());  // bit-exact
  EXPECT_LT((b.T_B_C.matrix() - a.T_B_C.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(b.rate_hz, a.rate_hz);
  EXPECT_EQ(b.name, a.name);
}

TEST(CameraYaml, DlvinsFormatRoundTripsAllModels) {
  const auto dir = makeTempDir("camera_yaml");
  int i = 0;
  for (CameraCalibration cal : sampleCalibrations()) {
    SCOPED_TRACE(std::string(cal.model->modelName()));
    cal.name = "cam" + std::to_string(i);
    const auto path = dir / (cal.name + ".yaml");
    saveCameraYaml(cal, path);
    expectSameCalibration(cal, loadCameraYaml(path));
    ++i;
  }
}

TEST(CameraYaml, EurocFormatRoundTripsAllModels) {
  const auto dir = makeTempDir("camera_yaml");
  int i = 0;
  for (CameraCalibration cal : sampleCalibrations()) {
    SCOPED_TRACE(std::string(cal.model->modelName()));
    cal.name = "cam" + std::to_string(i++);  // EuRoC files carry no name: it is the folder's
    const auto path = dir / cal.name / "sensor.yaml";
    std::filesystem::create_directories(path.parent_path());
    saveEurocSensorYaml(cal, path, "written by dlvins: test");
    expectSameCalibration(cal, loadCameraYaml(path));
    const std::string text = readText(path);
    // Kalibr / TUM-VI spellings of the models.
    if (cal.model->modelName() == "mei") {
      EXPECT_NE(text.find("camera_model: omni\n"), std::string::npos);
      EXPECT_NE(text.find("distortion_model: radial-tangential\n"), std::string::npos);
      EXPECT_NE(text.find("intrinsics: [1.5, 750.0, 750.0, 376.0, 240.0] #xi, fu, fv, cu, cv\n"), std::string::npos);
    } else if (cal.model->modelName() == "equidistant") {
      EXPECT_NE(text.find("camera_model: pinhole\n"), std::string::npos);
      EXPECT_NE(text.find("distortion_model: equidistant\n"), std::string::npos);
    }
    // Every non-integer number carries a '.', so YAML 1.1 readers (PyYAML: Kalibr) read floats.
    for (const std::string& number : maskNumbers(text).second)
      EXPECT_FALSE(number.find('e') != std::string::npos && number.find('.') == std::string::npos) << number;
  }
}

TEST(CameraYaml, ReadsDlvinsFileWithoutOptionalKeys) {
  const auto dir = makeTempDir("camera_yaml");
  const auto path = writeFile(dir / "front.yaml",
                              "model: equidistant\nwidth: 512\nheight: 512\n"
                              "parameters: [190.978, 190.973, 254.932, 256.897, 0.00348239, 0.000715035, "
                              "-0.00205324, 0.000202937]\n"
                              "T_B_C: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n");
  const CameraCalibration cal = loadCameraYaml(path);
  EXPECT_EQ(cal.name, "front");
  EXPECT_EQ(cal.rate_hz, 0.0);
  EXPECT_EQ(cal.model->modelName(), "equidistant");
  EXPECT_TRUE(cal.T_B_C.matrix().isIdentity(0.0));
}

TEST(CameraYaml, ReadsKalibrStyleOmniAndFiveCoefficientRadtan) {
  const auto dir = makeTempDir("camera_yaml");
  const std::string T_BS = "T_BS:\n  cols: 4\n  rows: 4\n  data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n";
  const auto omni =
      writeFile(dir / "omni" / "sensor.yaml", T_BS +
                                                  "resolution: [752, 480]\ncamera_model: omni\n"
                                                  "intrinsics: [1.5, 750, 751, 376, 240]\ndistortion_model: radtan\n"
                                                  "distortion_coefficients: [-0.05, 0.01, 0.0003, -0.0002]\n");
  const CameraCalibration a = loadCameraYaml(omni);
  EXPECT_EQ(a.model->modelName(), "mei");
  EXPECT_EQ(a.model->parameters(), (std::vector<double>{1.5, 750, 751, 376, 240, -0.05, 0.01, 0.0003, -0.0002}));
  const auto k3 = writeFile(dir / "k3" / "sensor.yaml",
                            T_BS +
                                "resolution: [640, 480]\ncamera_model: pinhole\n"
                                "intrinsics: [500, 500, 320, 240]\ndistortion_model: radial-tangential\n"
                                "distortion_coefficients: [-0.1, 0.02, 0.0, 0.0, 0.003]\n");
  EXPECT_EQ(loadCameraYaml(k3).model->parameters(), (std::vector<double>{500, 500, 320, 240, -0.1, 0.02, 0, 0, 0.003}));
  const auto none =
      writeFile(dir / "none" / "sensor.yaml", T_BS +
                                                  "resolution: [640, 480]\ncamera_model: pinhole\n"
                                                  "intrinsics: [500, 500, 320, 240]\ndistortion_model: none\n");
  EXPECT_EQ(loadCameraYaml(none).model->parameters(), (std::vector<double>{500, 500, 320, 240, 0, 0, 0, 0}));
}

// ---------------------------------------------------------------------------------------------
// Bad input: every error names the file, the line (1-based) and the key.

/// A small EuRoC-style file; the numbers on the left are the line numbers the cases refer to.
const std::vector<std::string> kEurocLines{
    /* 1 */ "# test camera",
    /* 2 */ "sensor_type: camera",
    /* 3 */ "comment: test",
    /* 4 */ "T_BS:",
    /* 5 */ "  cols: 4",
    /* 6 */ "  rows: 4",
    /* 7 */ "  data: [1.0, 0.0, 0.0, 0.1,",
    /* 8 */ "         0.0, 1.0, 0.0, 0.2,",
    /* 9 */ "         0.0, 0.0, 1.0, 0.3,",
    /* 10 */ "         0.0, 0.0, 0.0, 1.0]",
    /* 11 */ "rate_hz: 20",
    /* 12 */ "resolution: [752, 480]",
    /* 13 */ "camera_model: pinhole",
    /* 14 */ "intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv",
    /* 15 */ "distortion_model: radial-tangential",
    /* 16 */ "distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]",
};

const std::vector<std::string> kDlvinsLines{
    /* 1 */ "# dlvins camera",
    /* 2 */ "name: cam0",
    /* 3 */ "model: pinhole-radtan",
    /* 4 */ "width: 752",
    /* 5 */ "height: 480",
    /* 6 */ "parameters: [458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]",
    /* 7 */ "T_B_C: [1, 0, 0, 0.1,",
    /* 8 */ "        0, 1, 0, 0.2,",
    /* 9 */ "        0, 0, 1, 0.3,",
    /* 10 */ "        0, 0, 0, 1]",
    /* 11 */ "rate_hz: 20",
};

/// One bad file: `base` with some lines replaced, and the error it must give.
struct BadCase {
  std::string label;
  const std::vector<std::string>* base;
  std::vector<std::pair<int, std::string>> edits;  ///< (1-based line, new text); "<delete>" drops it
  int expected_line;
  std::string expected_field;
  std::string expected_message;  ///< a fragment of detail()
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.label; }

std::string render(const BadCase& c) {
  std::vector<std::string> lines = *c.base;
  for (const auto& [line_no, text] : c.edits) lines[static_cast<std::size_t>(line_no - 1)] = text;
  std::string out;
  for (const auto& line : lines)
    if (line != "<delete>") out += line + "\n";
  return out;
}

class CameraYamlBadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(CameraYamlBadInput, ErrorNamesFileLineAndKey) {
  const BadCase& c = GetParam();
  // The unmodified bases load fine, so each failure is the edit's.
  const auto dir = makeTempDir("camera_yaml_bad");
  ASSERT_NO_THROW(loadCameraYaml(writeFile(dir / "good" / "sensor.yaml", render({"", c.base, {}, 0, "", ""}))));
  const auto path = writeFile(dir / "cam0" / "sensor.yaml", render(c));
  try {
    (void)loadCameraYaml(path);
    FAIL() << "no InputError for:\n" << render(c);
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.where().file, path.string()) << what;
    EXPECT_EQ(e.where().line, c.expected_line) << what;
    EXPECT_EQ(e.where().field, c.expected_field) << what;
    EXPECT_NE(what.find(path.string() + ":" + std::to_string(c.expected_line) + ":"), std::string::npos) << what;
    if (!c.expected_field.empty()) {
      EXPECT_NE(what.find("field '" + c.expected_field + "'"), std::string::npos) << what;
    }
    EXPECT_NE(e.detail().find(c.expected_message), std::string::npos) << what;
  }
}

const auto* const E = &kEurocLines;
const auto* const D = &kDlvinsLines;

INSTANTIATE_TEST_SUITE_P(
    Cases, CameraYamlBadInput,
    ::testing::Values(
        // EuRoC / ASL sensor.yaml
        BadCase{"euroc_syntax_error", E, {{13, "camera_model: pinhole: extra"}}, 13, "", "YAML syntax error"},
        BadCase{"euroc_missing_intrinsics", E, {{14, "<delete>"}}, 2, "intrinsics", "missing key"},
        BadCase{"euroc_intrinsics_not_a_number",
                E,
                {{14, "intrinsics: [458.654, abc, 367.215, 248.375]"}},
                14,
                "intrinsics",
                "element 1 is not a number"},
        BadCase{"euroc_intrinsics_wrong_length",
                E,
                {{14, "intrinsics: [458.654, 457.296, 367.215]"}},
                14,
                "intrinsics",
                "expected 4 numbers, found 3"},
        BadCase{"euroc_intrinsics_scalar",
                E,
                {{14, "intrinsics: 458.654"}},
                14,
                "intrinsics",
                "expected a list of numbers"},
        BadCase{"euroc_negative_focal",
                E,
                {{14, "intrinsics: [-458.654, 457.296, 367.215, 248.375]"}},
                14,
                "intrinsics",
                "focal"},
        BadCase{"euroc_distortion_wrong_length",
                E,
                {{16, "distortion_coefficients: [-0.28, 0.07, 0.0001]"}},
                16,
                "distortion_coefficients",
                "expected 4 to 5 numbers, found 3"},
        BadCase{"euroc_data_wrong_length",
                E,
                {{9, "         0.0, 0.0, 1.0,"}},
                7,
                "T_BS.data",
                "expected 16 numbers, found 15"},
        BadCase{"euroc_data_not_rigid", E, {{8, "         0.0, 1.1, 0.0, 0.2,"}}, 7, "T_BS.data", "not a rotation"},
        BadCase{"euroc_data_reflection", E, {{9, "         0.0, 0.0, -1.0, 0.3,"}}, 7, "T_BS.data", "not a rotation"},
        BadCase{"euroc_data_bottom_row",
                E,
                {{10, "         0.0, 0.0, 0.5, 1.0]"}},
                7,
                "T_BS.data",
                "last row must be [0, 0, 0, 1]"},
        BadCase{"euroc_data_element_type",
                E,
                {{8, "         0.0, one, 0.0, 0.2,"}},
                8,
                "T_BS.data",
                "element 5 is not a number"},
        BadCase{"euroc_rows_not_4", E, {{6, "  rows: 3"}}, 6, "T_BS.rows", "expected 4, got 3"},
        BadCase{"euroc_missing_data",
                E,
                {{7, "<delete>"}, {8, "<delete>"}, {9, "<delete>"}, {10, "<delete>"}},
                5,
                "T_BS.data",
                "missing key 'data'"},
        BadCase{"euroc_unknown_camera_model",
                E,
                {{13, "camera_model: fisheye-xyz"}},
                13,
                "camera_model",
                "unsupported camera_model 'fisheye-xyz'"},
        BadCase{"euroc_unknown_distortion_model",
                E,
                {{15, "distortion_model: fov"}},
                15,
                "distortion_model",
                "unsupported distortion_model 'fov'"},
        BadCase{"euroc_omni_equidistant",
                E,
                {{13, "camera_model: omni"},
                 {14, "intrinsics: [1.5, 750, 750, 376, 240]"},
                 {15, "distortion_model: equidistant"}},
                15,
                "distortion_model",
                "unsupported distortion_model 'equidistant' for camera_model 'omni'"},
        BadCase{"euroc_resolution_length", E, {{12, "resolution: [752]"}}, 12, "resolution", "expected 2 numbers"},
        BadCase{"euroc_resolution_not_integer",
                E,
                {{12, "resolution: [752.5, 480]"}},
                12,
                "resolution",
                "expected an integer"},
        BadCase{"euroc_resolution_zero", E, {{12, "resolution: [0, 480]"}}, 12, "resolution", "width"},
        BadCase{"euroc_rate_not_a_number", E, {{11, "rate_hz: fast"}}, 11, "rate_hz", "expected a number"},
        BadCase{"euroc_not_a_camera", E, {{2, "sensor_type: imu"}}, 2, "sensor_type", "expected 'camera'"},
        // dlvins camera YAML
        BadCase{"dlvins_unknown_model", D, {{3, "model: fisheye-xyz"}}, 3, "model", "unknown camera model"},
        BadCase{"dlvins_parameters_count",
                D,
                {{6, "parameters: [458.654, 457.296, 367.215, 248.375, 0, 0, 0]"}},
                6,
                "parameters",
                "expected 8 or 9 parameters"},
        BadCase{"dlvins_zero_focal",
                D,
                {{6, "parameters: [0, 457.296, 367.215, 248.375, 0, 0, 0, 0]"}},
                6,
                "parameters",
                "focal"},
        BadCase{"dlvins_parameter_nan",
                D,
                {{6, "parameters: [458.654, .nan, 367.215, 248.375, 0, 0, 0, 0]"}},
                6,
                "parameters",
                "finite"},
        BadCase{"dlvins_width_not_integer", D, {{4, "width: abc"}}, 4, "width", "expected an integer"},
        BadCase{"dlvins_width_zero", D, {{4, "width: 0"}}, 4, "width", "width must be > 0"},
        BadCase{"dlvins_missing_height", D, {{5, "<delete>"}}, 2, "height", "missing key"},
        BadCase{"dlvins_T_B_C_length",
                D,
                {{9, "        0, 0, 1, 0.3]"}, {10, "<delete>"}},
                7,
                "T_B_C",
                "expected 16 numbers, found 12"},
        BadCase{"dlvins_T_B_C_not_rigid", D, {{7, "T_B_C: [2, 0, 0, 0.1,"}}, 7, "T_B_C", "not a rotation"},
        BadCase{"dlvins_unknown_key", D, {{11, "paramters: [1, 2]"}}, 11, "paramters", "unknown key 'paramters'"},
        BadCase{"dlvins_name_not_a_string", D, {{2, "name: [a, b]"}}, 2, "name", "expected a string"},
        BadCase{"dlvins_negative_rate", D, {{11, "rate_hz: -5"}}, 11, "rate_hz", "must be >= 0"},
        BadCase{"neither_format", D, {{3, "camera: pinhole-radtan"}}, 2, "model", "neither 'model'"}),
    [](const ::testing::TestParamInfo<BadCase>& param_info) { return param_info.param.label; });

TEST(CameraYaml, MissingOrUnreadableFileNamesTheFile) {
  const auto dir = makeTempDir("camera_yaml");
  for (const auto& path : {dir / "nope" / "sensor.yaml", dir}) {
    try {
      (void)loadCameraYaml(path);
      FAIL() << "no InputError for " << path;
    } catch (const InputError& e) {
      EXPECT_EQ(e.where().file, path.string());
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  }
  const auto empty = writeFile(dir / "empty.yaml", "");
  try {
    (void)loadCameraYaml(empty);
    FAIL() << "no InputError for an empty file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(empty.string()), std::string::npos) << e.what();
    EXPECT_NE(e.detail().find("expected a YAML map"), std::string::npos) << e.what();
  }
}

TEST(CameraYaml, SaveToUnwritablePathThrowsInputError) {
  const auto dir = makeTempDir("camera_yaml");
  const CameraCalibration cal = sampleCalibrations().front();
  // Missing folders are created; a regular file where a folder should be cannot be written through.
  std::ofstream(dir / "a_file") << "x";
  EXPECT_THROW(saveCameraYaml(cal, dir / "a_file" / "cam.yaml"), InputError);
  EXPECT_THROW(saveEurocSensorYaml(cal, dir / "a_file" / "sensor.yaml"), InputError);
  saveCameraYaml(cal, dir / "new_dir" / "cam.yaml");
  EXPECT_EQ(loadCameraYaml(dir / "new_dir" / "cam.yaml").name, cal.name);
  EXPECT_THROW(saveCameraYaml(CameraCalibration{}, dir / "cam.yaml"), InputError);
}

}  // namespace
}  // namespace dlvins::camera
