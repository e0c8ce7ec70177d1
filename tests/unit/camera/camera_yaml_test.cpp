// Camera calibration files: the real EuRoC sensor.yaml files, save / load round trips in both
// formats, the EuRoC layout, and errors that name the file, the line and the key.

#include <fstream>
#include <numbers>
#include <regex>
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

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

/// The values of the EuRoC files, typed in from the dataset (independent of the loader).
const std::vector<double> kCam0Intrinsics{458.654, 457.296, 367.215, 248.375,
                                          -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
const double kCam0T_BS[16] = {0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
                              0.999557249008,  0.0149672133247, 0.025715529948,   -0.064676986768,
                              -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
                              0.0,             0.0,             0.0,              1.0};
const std::vector<double> kCam1Intrinsics{457.587, 456.134, 379.999, 255.238,
                                          -0.28368365, 0.07451284, -0.00010473, -3.55590700e-05};
const double kCam1T_BS[16] = {0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
                              0.999598781151,  0.0130119051815, 0.0251588363115, 0.0453689425024,
                              -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,
                              0.0,             0.0,             0.0,             1.0};

Eigen::Matrix4d rowMajor(const double (&v)[16]) {
  return Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(v);
}

TEST(CameraYaml, LoadsTheRealEurocCam0AndCam1) {
  DLVINS_REQUIRE_SHARED();
  const CameraCalibration cam0 = loadCameraYaml(eurocSensorYaml("cam0"));
  const CameraCalibration cam1 = loadCameraYaml(eurocSensorYaml("cam1"));
  for (const auto* [cal, intrinsics, T_BS, name] :
       {std::tuple{&cam0, &kCam0Intrinsics, &kCam0T_BS, "cam0"}, std::tuple{&cam1, &kCam1Intrinsics, &kCam1T_BS, "cam1"}}) {
    (void)0;
  }
  const struct {
    const CameraCalibration& cal;
    const std::vector<double>& intrinsics;
    Eigen::Matrix4d T_BS;
    std::string name;
  } expected[] = {{cam0, kCam0Intrinsics, rowMajor(kCam0T_BS), "cam0"}, {cam1, kCam1Intrinsics, rowMajor(kCam1T_BS), "cam1"}};
  for (const auto& e : expected) {
    SCOPED_TRACE(e.name);
    ASSERT_NE(e.cal.model, nullptr);
    EXPECT_EQ(e.cal.name, e.name);
    EXPECT_EQ(e.cal.model->modelName(), "pinhole-radtan");
    EXPECT_EQ(e.cal.model->width(), 752);
    EXPECT_EQ(e.cal.model->height(), 480);
    EXPECT_EQ(e.cal.model->parameters(), e.intrinsics);  // exact: same decimal text, same doubles
    EXPECT_EQ(e.cal.rate_hz, 20.0);
    // The file's rotation is orthonormal to ~1e-11; the loader re-orthonormalizes it.
    EXPECT_LT((e.cal.T_B_C.matrix() - e.T_BS).cwiseAbs().maxCoeff(), 1e-9) << e.cal.T_B_C.matrix();
    EXPECT_EQ(e.cal.T_B_C.translation(), Eigen::Vector3d(e.T_BS.topRightCorner<3, 1>()));
  }
  // Stereo baseline of the VI-Sensor: about 11 cm, almost purely along x of cam0.
  const SE3 T_C0_C1 = cam0.T_B_C.inverse() * cam1.T_B_C;
  const Eigen::Vector3d independent =
      (rowMajor(kCam0T_BS).inverse() * rowMajor(kCam1T_BS)).topRightCorner<3, 1>();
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
  const std::regex number(R"(-?[0-9]+(\.[0-9]*)?(e[-+]?[0-9]+)?)");
  const auto masked = [&](const std::string& text) { return splitLines(std::regex_replace(text, number, "N")); };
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
  for (const CameraCalibration& cal : sampleCalibrations()) {
    SCOPED_TRACE(cal.model->modelName());
    const auto path = dir / fmt_name(i++);
    saveCameraYaml(cal, path);
    expectSameCalibration(cal, loadCameraYaml(path));
  }
}

}  // namespace
}  // namespace dlvins::camera
