// The dataset configs of configs/datasets/: each composes, its calibration folder loads, its camera
// models round-trip over the image, its masks load and bound the front-end, and its numbers are the
// reference files' (read from ../shared/data/calibration, so that a transcription error fails).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <Eigen/Geometry>

#include "dlvins/camera/camera_yaml.h"
#include "dlvins/frontend/tracker.h"
#include "dlvins/io/calibration_folder.h"
#include "dlvins/io/image_io.h"
#include "dlvins/pipeline/runner.h"
#include "support/test_paths.h"

namespace dlvins {
namespace {

namespace fs = std::filesystem;
using testing::sharedDir;
using testing::sourceDir;

fs::path configsDir() { return sourceDir() / "configs"; }

std::vector<std::string> datasetConfigNames() {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(configsDir() / "datasets"))
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

pipeline::RunOptions compose(const std::string& name) {
  pipeline::RunOptions options;
  pipeline::composeRunOptions(options, configsDir(), name, {}, {});
  return options;
}

/// The dataset's calibration folder with its masks loaded (cameras as the run would use them).
io::CalibrationFolder loadCalibration(const pipeline::RunOptions& o) {
  io::CalibrationFolder folder =
      io::readCalibrationFolder(o.reader.resolve(o.reader.calibration, "calibration"), o.mode == "mono" ? 1 : 0);
  io::loadMasks(folder.cameras, o.reader);
  return folder;
}

fs::path calibrationDir(const std::string& name) { return configsDir() / "datasets" / name; }

/// A reference file of ../shared/data/calibration as YAML: OpenCV's "%YAML:1.0" directive (which
/// yaml-cpp rejects) dropped; `!!opencv-matrix` tags are ignored.
YAML::Node reference(const std::string& relative) {
  const fs::path path = sharedDir() / "data" / "calibration" / relative;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::stringstream text;
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("%YAML", 0) != 0) text << line << '\n';
  return YAML::Load(text.str());
}

std::vector<double> numbers(const YAML::Node& node) {
  std::vector<double> v;
  if (node.IsMap()) return numbers(node["data"]);
  for (const auto& x : node) {
    if (x.IsSequence())
      for (const auto& y : x) v.push_back(y.as<double>());
    else
      v.push_back(x.as<double>());
  }
  return v;
}

Eigen::Matrix4d matrix(const std::vector<double>& v) {
  EXPECT_EQ(v.size(), 16u);
  return Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(v.data());
}

/// The T_BS numbers of one of our sensor.yaml files, as written.
Eigen::Matrix4d writtenTbs(const fs::path& sensor_yaml) {
  return matrix(numbers(YAML::LoadFile(sensor_yaml.string())["T_BS"]));
}

Eigen::Matrix4d inverseRigid(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -T.topLeftCorner<3, 3>().transpose() * T.topRightCorner<3, 1>();
  return inv;
}

void expectSameNumbers(const std::vector<double>& ours, const std::vector<double>& theirs, const std::string& what) {
  ASSERT_EQ(ours.size(), theirs.size()) << what;
  for (std::size_t i = 0; i < ours.size(); ++i) EXPECT_DOUBLE_EQ(ours[i], theirs[i]) << what << " [" << i << "]";
}

void expectSameMatrix(const Eigen::Matrix4d& ours, const Eigen::Matrix4d& theirs, double tolerance,
                      const std::string& what) {
  EXPECT_LE((ours - theirs).cwiseAbs().maxCoeff(), tolerance) << what << "\nours:\n"
                                                              << ours << "\nreference:\n"
                                                              << theirs;
}

/// VINS-Fusion / DL-VINS camera YAML (model_type PINHOLE or MEI) as dlvins parameters.
std::vector<double> vinsCameraParameters(const YAML::Node& y) {
  const auto p = y["projection_parameters"], d = y["distortion_parameters"];
  std::vector<double> v;
  const std::string model = y["model_type"].as<std::string>();
  if (model == "MEI") {
    v = {y["mirror_parameters"]["xi"].as<double>(), p["gamma1"].as<double>(), p["gamma2"].as<double>(),
         p["u0"].as<double>(), p["v0"].as<double>()};
  } else {
    EXPECT_EQ(model, "PINHOLE");
    v = {p["fx"].as<double>(), p["fy"].as<double>(), p["cx"].as<double>(), p["cy"].as<double>()};
  }
  for (const char* k : {"k1", "k2", "p1", "p2"}) v.push_back(d[k].as<double>());
  return v;
}

// ---------------------------------------------------------------------------------------------
// Lens-circle masks (TUM-VI). OpenVINS masks TUM-VI's dark corners with mask_tumvi0/1.png (not
// copyable). Ours are the circle fitted to their boundary (an algebraic least-squares circle fit of
// the 0/255 transitions; residuals 0.4 / 1.6 px), usable (255) inside, 0 outside.

struct LensCircle {
  const char* file;
  double cx, cy, radius;  // [px], (0,0) = centre of the top-left pixel
  const char* reference;  // OpenVINS's mask (white = masked out there)
};
constexpr LensCircle kTumViCircles[] = {
    {"tum_vi/mask_cam0.png", 251.0, 257.0, 307.2, "tum_vi/rpng_open_vins/mask_tumvi0.png"},
    {"tum_vi/mask_cam1.png", 252.4, 251.5, 309.8, "tum_vi/rpng_open_vins/mask_tumvi1.png"},
};

Image8U lensCircleMask(int width, int height, const LensCircle& c) {
  Image8U mask;
  mask.width = width;
  mask.height = height;
  mask.pixels.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      mask.pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)] =
          std::hypot(x - c.cx, y - c.cy) <= c.radius ? 255 : 0;
  return mask;
}

// The committed masks are what lensCircleMask makes. To write them again:
//   DLVINS_WRITE_DATASET_MASKS=1 build/release/tests/dataset_configs_test --gtest_filter='*LensCircle*'
TEST(DatasetConfigs, TumViMasksAreTheLensCircle) {
  const bool write = std::getenv("DLVINS_WRITE_DATASET_MASKS") != nullptr;
  for (const auto& c : kTumViCircles) {
    const fs::path path = configsDir() / "datasets" / c.file;
    const Image8U expected = lensCircleMask(512, 512, c);
    if (write) io::writePng(expected, path);
    const Image8U ours = io::readGrayImage(path);
    ASSERT_EQ(ours.width, 512);
    ASSERT_EQ(ours.height, 512);
    EXPECT_EQ(ours.pixels, expected.pixels) << path << " is not the lens circle it documents";
    if (sharedDir().empty()) continue;
    // OpenVINS's mask, inverted to dlvins's convention, agrees except along the anti-aliased rim.
    const Image8U theirs = io::readGrayImage(sharedDir() / "data" / "calibration" / c.reference);
    ASSERT_EQ(theirs.pixels.size(), ours.pixels.size());
    std::size_t differ = 0, masked = 0;
    for (std::size_t i = 0; i < ours.pixels.size(); ++i) {
      const bool usable_theirs = theirs.pixels[i] < 128;
      differ += usable_theirs != (ours.pixels[i] != 0);
      masked += ours.pixels[i] == 0;
    }
    EXPECT_GT(masked, 10000u) << c.file;                     // the corners are masked
    EXPECT_LT(differ, ours.pixels.size() / 1000) << c.file;  // < 0.1 % of the pixels
  }
}

// ---------------------------------------------------------------------------------------------

TEST(DatasetConfigs, EveryConfigComposesAndItsCalibrationLoads) {
  const auto names = datasetConfigNames();
  for (const char* expected :
       {"euroc", "euroc_vins", "ntu_viral", "botanic_garden", "botanic_garden_rgb", "subt_mrs", "tum_vi"})
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  for (const auto& name : names) {
    SCOPED_TRACE(name);
    pipeline::RunOptions o;
    ASSERT_NO_THROW(o = compose(name));
    if (o.reader.calibration.empty()) {  // a folder's own calibration (euroc)
      EXPECT_EQ(name, "euroc");
      continue;
    }
    io::CalibrationFolder calib;
    ASSERT_NO_THROW(calib = loadCalibration(o));
    EXPECT_EQ(calib.cameras.size(), o.mode == "mono" ? 1u : 2u);
    EXPECT_FALSE(o.reader.topics.cam0.empty());
    EXPECT_FALSE(o.reader.topics.imu.empty());
    for (const auto& cam : calib.cameras) {
      // A rigid camera pose with a plausible lever arm (under 0.5 m from the IMU).
      EXPECT_LT(cam.T_B_C.translation().norm(), 0.5) << cam.name;
      EXPECT_NEAR(cam.T_B_C.rotation().determinant(), 1.0, 1e-9) << cam.name;
    }
    const auto& n = calib.imu.noise;
    for (double v : {n.gyro_noise_density, n.gyro_random_walk, n.accel_noise_density, n.accel_random_walk})
      EXPECT_GT(v, 0.0);
    EXPECT_TRUE(calib.imu.T_B_I.matrix().isIdentity(1e-12));  // body = IMU in all of them
  }
}

TEST(DatasetConfigs, CameraModelsRoundTripOverTheImage) {
  for (const auto& name : datasetConfigNames()) {
    const pipeline::RunOptions o = compose(name);
    if (o.reader.calibration.empty()) continue;
    const auto calib = loadCalibration(o);
    for (const auto& cam : calib.cameras) {
      SCOPED_TRACE(name + " " + cam.name);
      const auto& model = *cam.model;
      std::size_t tried = 0, valid = 0;
      double worst = 0.0;
      for (int y = 0; y < model.height(); y += 4) {
        for (int x = 0; x < model.width(); x += 4) {
          const Eigen::Vector2d uv(x == 0 ? 0.0 : x - 0.5, y == 0 ? 0.0 : y - 0.5);
          if (!cam.usable(uv.x(), uv.y())) continue;
          ++tried;
          Eigen::Vector3d bearing;
          if (!model.unproject(uv, bearing)) continue;
          EXPECT_NEAR(bearing.norm(), 1.0, 1e-12);
          Eigen::Vector2d back;
          ASSERT_TRUE(model.project(bearing, back)) << uv.transpose();
          worst = std::max(worst, (back - uv).norm());
          ++valid;
        }
      }
      EXPECT_LT(worst, 1e-6) << "px";
      // Every usable pixel of these lenses is in the models' valid region (the corners of the
      // strongly distorted EuRoC / NTU pinholes included).
      EXPECT_EQ(valid, tried);
      EXPECT_GT(tried, 10000u);
    }
  }
}

TEST(DatasetConfigs, SubtMeiModelIsValidOverTheWholeImage) {
  // Why subt_mrs ships no mask of its own: every pixel's ray is in front of the camera.
  const auto calib = loadCalibration(compose("subt_mrs"));
  const auto& model = *calib.cameras.at(0).model;
  EXPECT_EQ(model.modelName(), "mei");
  double max_angle = 0.0;
  for (int y = 0; y < model.height(); ++y)
    for (int x = 0; x < model.width(); ++x) {
      Eigen::Vector3d b;
      ASSERT_TRUE(model.unproject(Eigen::Vector2d(x, y), b)) << x << " " << y;
      EXPECT_GT(b.z(), 0.0);
      max_angle = std::max(max_angle, std::acos(b.z()));
    }
  EXPECT_LT(max_angle * 180.0 / M_PI, 80.0);  // 79 deg in the corners
}

/// A grey image with texture everywhere (blocks of random brightness, blurred by averaging).
Image8U texturedImage(int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> level(0, 255);
  constexpr int kBlock = 7;
  const int bw = width / kBlock + 2, bh = height / kBlock + 2;
  std::vector<int> blocks(static_cast<std::size_t>(bw * bh));
  for (auto& b : blocks) b = level(rng);
  Image8U img;
  img.width = width;
  img.height = height;
  img.pixels.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      img.pixels[static_cast<std::size_t>(y * width + x)] =
          static_cast<std::uint8_t>(blocks[static_cast<std::size_t>((y / kBlock) * bw + x / kBlock)]);
  return img;
}

/// Keypoints the gftt_lk front-end (as the config composes it) puts in masked-out pixels, over a few
/// frames of a textured image moving by a pixel per frame; also counts all keypoints.
std::pair<std::size_t, std::size_t> keypointsOutsideMask(pipeline::RunOptions o,
                                                         const std::vector<camera::CameraCalibration>& cameras,
                                                         const std::vector<camera::CameraCalibration>& masks_from) {
  // Dense keypoints, so that the masked rims (5 % of a TUM-VI image, in its corners) would get some.
  o.tracker.max_features = 1500;
  o.tracker.min_distance_px = 6;
  o.extractor.min_distance_px = 6;
  auto tracker =
      frontend::makeFrontend("gftt", "lk", cameras, {o.extractor, o.tracker, o.lk, o.verifier, o.matcher, o.stereo});
  const int w = cameras[0].model->width(), h = cameras[0].model->height();
  const Image8U base = texturedImage(w + 8, h + 8, 7);
  std::size_t outside = 0, total = 0;
  for (int f = 0; f < 4; ++f) {
    std::vector<Image8U> images(cameras.size());
    for (std::size_t c = 0; c < cameras.size(); ++c) {
      auto& img = images[c];
      img.width = w;
      img.height = h;
      img.pixels.resize(static_cast<std::size_t>(w * h));
      const int dx = f + static_cast<int>(c) * 3;  // cam1 sees the texture shifted (a disparity)
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) img.pixels[static_cast<std::size_t>(y * w + x)] = base.at(x + dx, y + 2);
    }
    std::vector<const Image8U*> ptrs;
    for (const auto& img : images) ptrs.push_back(&img);
    const auto frame = tracker->track(static_cast<Timestamp>(f) * 50'000'000, static_cast<std::uint64_t>(f), ptrs);
    for (std::size_t c = 0; c < frame.cameras.size() && c < masks_from.size(); ++c)
      for (const auto& kp : frame.cameras[c].keypoints_px) {
        ++total;
        outside += !masks_from[c].usable(kp.x(), kp.y());
      }
  }
  return {outside, total};
}

TEST(DatasetConfigs, FrontendRespectsTheConfiguredMasks) {
  std::size_t configs_with_masks = 0;
  for (const auto& name : datasetConfigNames()) {
    const pipeline::RunOptions o = compose(name);
    if (o.reader.calibration.empty() || (o.reader.mask.cam0.empty() && o.reader.mask.cam1.empty())) continue;
    SCOPED_TRACE(name);
    ++configs_with_masks;
    const auto calib = loadCalibration(o);
    for (const auto& cam : calib.cameras) ASSERT_TRUE(cam.mask) << cam.name;
    const auto [outside, total] = keypointsOutsideMask(o, calib.cameras, calib.cameras);
    EXPECT_GT(total, 200u);
    EXPECT_EQ(outside, 0u) << "of " << total << " keypoints";
    // Not vacuous. TUM-VI's lens circle lies at about 92 deg off axis, where the front-end already
    // drops every keypoint (bearings behind the image plane): so the check runs again with a band
    // down the middle of the image masked too, which the front-end fills without masks.
    auto banded = calib.cameras;
    for (auto& cam : banded) {
      auto mask = std::make_shared<Image8U>(*cam.mask);
      for (int y = 0; y < mask->height; ++y)
        for (int x = mask->width / 2 - 40; x < mask->width / 2 + 40; ++x)
          mask->pixels[static_cast<std::size_t>(y * mask->width + x)] = 0;
      cam.mask = std::move(mask);
    }
    const auto [outside_banded, total_banded] = keypointsOutsideMask(o, banded, banded);
    EXPECT_GT(total_banded, 200u);
    EXPECT_EQ(outside_banded, 0u) << "of " << total_banded << " keypoints";
    auto unmasked = calib.cameras;
    for (auto& cam : unmasked) cam.mask.reset();
    const auto [outside_unmasked, total_unmasked] = keypointsOutsideMask(o, unmasked, banded);
    EXPECT_GT(outside_unmasked, 50u) << "of " << total_unmasked;
  }
  EXPECT_GE(configs_with_masks, 1u);
}

// ---------------------------------------------------------------------------------------------
// Independent facts.

const camera::CameraCalibration& cameraOf(const io::CalibrationFolder& f, std::size_t c) { return f.cameras.at(c); }
double fx(const camera::CameraCalibration& cam) {
  return cam.model->parameters().at(cam.model->modelName() == "mei" ? 1 : 0);
}
SE3 cam0FromCam1(const io::CalibrationFolder& f) { return f.cameras.at(0).T_B_C.inverse() * f.cameras.at(1).T_B_C; }

TEST(DatasetConfigs, NtuViralCam0IsTheRightCamera) {
  const auto calib = loadCalibration(compose("ntu_viral"));
  EXPECT_NEAR(fx(cameraOf(calib, 0)), 431.3364, 1e-4);  // camRight.yaml
  EXPECT_NEAR(fx(cameraOf(calib, 1)), 425.0259, 1e-4);  // camLeft.yaml
  // The left camera sits at -x (to the left) of the right one, 0.26 m away.
  const Eigen::Vector3d t = cam0FromCam1(calib).translation();
  EXPECT_LT(t.x(), -0.25);
  EXPECT_NEAR(t.norm(), 0.259, 0.002);
  const auto o = compose("ntu_viral");
  EXPECT_EQ(o.reader.topics.cam0, "/right/image_raw");
  EXPECT_EQ(o.reader.topics.cam1, "/left/image_raw");
  EXPECT_EQ(o.reader.topics.imu, "/imu/imu");
  EXPECT_EQ(calib.imu.rate_hz, 385.0);
}

TEST(DatasetConfigs, BotanicGardenBaselineIs254mm) {
  for (const char* name : {"botanic_garden", "botanic_garden_rgb"}) {
    const auto calib = loadCalibration(compose(name));
    const Eigen::Vector3d t = cam0FromCam1(calib).translation();
    EXPECT_NEAR(t.norm(), 0.254, 0.001) << name;
    EXPECT_GT(t.x(), 0.25) << name << ": cam1 is the right camera";
    EXPECT_EQ(cameraOf(calib, 0).model->width(), 960);
    EXPECT_EQ(cameraOf(calib, 0).model->height(), 600);
    EXPECT_EQ(calib.imu.rate_hz, 400.0);
  }
}

TEST(DatasetConfigs, EurocVinsPinholeDiffersFromEurocsOwn) {
  const auto calib = loadCalibration(compose("euroc_vins"));
  EXPECT_NEAR(fx(cameraOf(calib, 0)), 461.1586, 1e-4);
  DLVINS_REQUIRE_SHARED();
  const auto own =
      camera::loadCameraYaml(sharedDir() / "data" / "euroc_MH_01_easy_clip" / "mav0" / "cam0" / "sensor.yaml");
  EXPECT_NEAR(fx(own), 458.654, 1e-9);
  // Same extrinsics, other intrinsics.
  EXPECT_LT((own.T_B_C.matrix() - cameraOf(calib, 0).T_B_C.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(cam0FromCam1(calib).translation().norm(), 0.110, 0.001);
}

TEST(DatasetConfigs, TumViIsEquidistant512) {
  const auto calib = loadCalibration(compose("tum_vi"));
  for (const auto& cam : calib.cameras) {
    EXPECT_EQ(cam.model->modelName(), "equidistant");
    EXPECT_EQ(cam.model->width(), 512);
    EXPECT_EQ(cam.model->height(), 512);
  }
  EXPECT_NEAR(fx(cameraOf(calib, 0)), 190.978, 1e-3);
  EXPECT_NEAR(cam0FromCam1(calib).translation().norm(), 0.101, 0.001);
}

// ---------------------------------------------------------------------------------------------
// Our numbers are the reference files' numbers.

struct CameraReference {
  const char* config;
  std::size_t camera;
  const char* ours;  // under configs/datasets/
};

void expectCameraMatches(const std::string& config, std::size_t c, const std::vector<double>& reference_parameters,
                         const Eigen::Matrix4d& reference_T_B_C, const char* sensor_yaml) {
  SCOPED_TRACE(config + " cam" + std::to_string(c));
  const auto calib = loadCalibration(compose(config));
  expectSameNumbers(cameraOf(calib, c).model->parameters(), reference_parameters, "intrinsics");
  // As written (digit for digit), and as loaded (a rotation to 1e-6 of the written matrix).
  expectSameMatrix(writtenTbs(configsDir() / "datasets" / sensor_yaml), reference_T_B_C, 1e-15, "T_BS as written");
  expectSameMatrix(cameraOf(calib, c).T_B_C.matrix(), reference_T_B_C, 1e-6, "T_B_C as loaded");
}

void expectNoiseMatches(const std::string& config, double acc_n, double gyr_n, double acc_w, double gyr_w) {
  SCOPED_TRACE(config);
  const auto& n = loadCalibration(compose(config)).imu.noise;
  EXPECT_DOUBLE_EQ(n.accel_noise_density, acc_n);
  EXPECT_DOUBLE_EQ(n.gyro_noise_density, gyr_n);
  EXPECT_DOUBLE_EQ(n.accel_random_walk, acc_w);
  EXPECT_DOUBLE_EQ(n.gyro_random_walk, gyr_w);
}

/// DL-VINS's ROS 2 parameter file: its IMU noise and body_T_camN.
YAML::Node dlvinsParameters(const std::string& relative) {
  return reference(relative)["dl_vins_component"]["ros__parameters"];
}
void expectDlvinsNoise(const std::string& config, const YAML::Node& p) {
  expectNoiseMatches(config, p["acc_noise"].as<double>(), p["gyr_noise"].as<double>(), p["acc_bias_noise"].as<double>(),
                     p["gyr_bias_noise"].as<double>());
}

TEST(DatasetConfigs, EurocVinsMatchesVinsFusionFiles) {
  DLVINS_REQUIRE_SHARED();
  const auto stereo = reference("euroc/brytsknguyen_VINS-Fusion/euroc_stereo_imu_config.yaml");
  expectCameraMatches("euroc_vins", 0,
                      vinsCameraParameters(reference("euroc/brytsknguyen_VINS-Fusion/cam0_pinhole.yaml")),
                      matrix(numbers(stereo["body_T_cam0"])), "euroc_vins/cam0/sensor.yaml");
  expectCameraMatches("euroc_vins", 1,
                      vinsCameraParameters(reference("euroc/brytsknguyen_VINS-Fusion/cam1_pinhole.yaml")),
                      matrix(numbers(stereo["body_T_cam1"])), "euroc_vins/cam1/sensor.yaml");
  const auto p = dlvinsParameters("euroc/dl_vins_factory/stereo_gftt_cpu.yaml");
  expectDlvinsNoise("euroc_vins", p);
  expectNoiseMatches("euroc_vins", stereo["acc_n"].as<double>(), stereo["gyr_n"].as<double>(),
                     stereo["acc_w"].as<double>(), stereo["gyr_w"].as<double>());
  expectSameMatrix(matrix(numbers(p["body_T_cam0"])), matrix(numbers(stereo["body_T_cam0"])), 0.0,
                   "DL-VINS = VINS-Fusion");
  EXPECT_DOUBLE_EQ(-compose("euroc_vins").estimator.gravity.z(), p["gravity"].as<double>());
}

TEST(DatasetConfigs, NtuViralMatchesVinsFusionFiles) {
  DLVINS_REQUIRE_SHARED();
  const auto stereo = reference("ntu_viral/brytsknguyen_VINS-Fusion/viral_stereo_imu_config.yaml");
  EXPECT_EQ(stereo["cam0_calib"].as<std::string>(), "camRight.yaml");
  EXPECT_EQ(stereo["image0_topic"].as<std::string>(), compose("ntu_viral").reader.topics.cam0);
  EXPECT_EQ(stereo["image1_topic"].as<std::string>(), compose("ntu_viral").reader.topics.cam1);
  EXPECT_EQ(stereo["imu_topic"].as<std::string>(), compose("ntu_viral").reader.topics.imu);
  expectCameraMatches("ntu_viral", 0,
                      vinsCameraParameters(reference("ntu_viral/brytsknguyen_VINS-Fusion/camRight.yaml")),
                      matrix(numbers(stereo["body_T_cam0"])), "ntu_viral/cam0/sensor.yaml");
  expectCameraMatches("ntu_viral", 1,
                      vinsCameraParameters(reference("ntu_viral/brytsknguyen_VINS-Fusion/camLeft.yaml")),
                      matrix(numbers(stereo["body_T_cam1"])), "ntu_viral/cam1/sensor.yaml");
  const auto p = dlvinsParameters("ntu_viral/dl_vins_factory/stereo_gftt_cpu.yaml");
  expectDlvinsNoise("ntu_viral", p);
  expectNoiseMatches("ntu_viral", stereo["acc_n"].as<double>(), stereo["gyr_n"].as<double>(),
                     stereo["acc_w"].as<double>(), stereo["gyr_w"].as<double>());
  expectSameMatrix(matrix(numbers(p["body_T_cam1"])), matrix(numbers(stereo["body_T_cam1"])), 0.0,
                   "DL-VINS = VINS-Fusion");
  EXPECT_EQ(compose("ntu_viral").estimator.estimate_extrinsics, p["estimate_extrinsic"].as<bool>());
}

TEST(DatasetConfigs, BotanicGardenMatchesCalibChain) {
  DLVINS_REQUIRE_SHARED();
  const std::string bg = "botanic_garden/robot-pesg_BotanicGarden/";
  const auto chain = reference(bg + "calib/extrinsics/calib_chain.yaml");
  const char* intrinsics[] = {"dalsa_gray0_down.yaml", "dalsa_gray1_down.yaml", "dalsa_rgb0_down.yaml",
                              "dalsa_rgb1_down.yaml"};
  const char* extrinsics[] = {"T_xsens_gray0", "T_xsens_gray1", "T_xsens_rgb0", "T_xsens_rgb1"};
  for (std::size_t i = 0; i < 4; ++i) {
    const std::string config = i < 2 ? "botanic_garden" : "botanic_garden_rgb";
    const std::string ours = config + "/cam" + std::to_string(i % 2) + "/sensor.yaml";
    // calib_chain's T_xsens_camN is "camN in Xsens coordinates", the camera's pose in the IMU frame.
    expectCameraMatches(config, i % 2, vinsCameraParameters(reference(bg + "calib/camera_intrinsics/" + intrinsics[i])),
                        matrix(numbers(chain[extrinsics[i]])), ours.c_str());
  }
  // The chain's own stereo transforms agree with the two IMU-camera ones (Kalibr: 1.1 mm).
  const auto grey = loadCalibration(compose("botanic_garden"));
  EXPECT_LT((cam0FromCam1(grey).translation() - matrix(numbers(chain["T_gray0_gray1"])).topRightCorner<3, 1>()).norm(),
            0.002);
  const auto rgb = loadCalibration(compose("botanic_garden_rgb"));
  EXPECT_LT((cam0FromCam1(rgb).translation() - matrix(numbers(chain["T_rgb0_rgb1"])).topRightCorner<3, 1>()).norm(),
            0.002);
  const auto p = dlvinsParameters("botanic_garden/dl_vins_factory/stereo_gftt_cpu.yaml");
  expectDlvinsNoise("botanic_garden", p);
  expectDlvinsNoise("botanic_garden_rgb", p);
  expectSameMatrix(matrix(numbers(p["body_T_cam0"])), matrix(numbers(chain["T_xsens_gray0"])), 0.0,
                   "DL-VINS = calib_chain");
  const auto xsens = reference(bg + "calib/imu_intrinsics/xsens_imu_param.yaml");
  EXPECT_EQ(grey.imu.rate_hz, xsens["update_rate"].as<double>());
  EXPECT_EQ(compose("botanic_garden").reader.topics.imu, xsens["rostopic"].as<std::string>());
}

TEST(DatasetConfigs, SubtMrsMatchesDlvinsFiles) {
  DLVINS_REQUIRE_SHARED();
  const auto p = dlvinsParameters("subt_mrs/dl_vins_factory/mono_gftt_cpu.yaml");
  expectCameraMatches("subt_mrs", 0, vinsCameraParameters(reference("subt_mrs/dl_vins_factory/cam_rc7_mei.yaml")),
                      matrix(numbers(p["body_T_cam0"])), "subt_mrs/cam0/sensor.yaml");
  expectDlvinsNoise("subt_mrs", p);
  const auto o = compose("subt_mrs");
  EXPECT_EQ(o.mode, "mono");
  EXPECT_EQ(o.estimator.estimate_td, p["estimate_td"].as<bool>());
  EXPECT_EQ(o.estimator.td, p["initial_td"].as<double>());
  EXPECT_EQ(o.estimator.estimate_extrinsics, p["estimate_extrinsic"].as<bool>());
  EXPECT_DOUBLE_EQ(o.estimator.alignment.max_accel_bias, p["init_max_abias_norm"].as<double>());
}

TEST(DatasetConfigs, TumViMatchesOpenVinsKalibrChains) {
  DLVINS_REQUIRE_SHARED();
  const auto chain = reference("tum_vi/rpng_open_vins/kalibr_imucam_chain.yaml");
  for (std::size_t c = 0; c < 2; ++c) {
    const auto cam = chain["cam" + std::to_string(c)];
    std::vector<double> parameters = numbers(cam["intrinsics"]);
    for (double k : numbers(cam["distortion_coeffs"])) parameters.push_back(k);
    EXPECT_EQ(cam["distortion_model"].as<std::string>(), "equidistant");
    // Kalibr's T_cam_imu maps IMU points into the camera; T_B_C is its inverse.
    const Eigen::Matrix4d T_B_C = inverseRigid(matrix(numbers(cam["T_cam_imu"])));
    const std::string ours = "tum_vi/cam" + std::to_string(c) + "/sensor.yaml";
    SCOPED_TRACE(ours);
    const auto calib = loadCalibration(compose("tum_vi"));
    expectSameNumbers(cameraOf(calib, c).model->parameters(), parameters, "intrinsics");
    expectSameMatrix(writtenTbs(calibrationDir("tum_vi") / ("cam" + std::to_string(c)) / "sensor.yaml"), T_B_C, 1e-15,
                     "T_BS as written");
    expectSameMatrix(cameraOf(calib, c).T_B_C.matrix(), T_B_C, 1e-9, "T_B_C as loaded");
    EXPECT_EQ(
        compose("tum_vi").reader.topics.*(c == 0 ? &io::SourceOptions::Topics::cam0 : &io::SourceOptions::Topics::cam1),
        cam["rostopic"].as<std::string>());
  }
  const auto imu = reference("tum_vi/rpng_open_vins/kalibr_imu_chain.yaml")["imu0"];
  expectNoiseMatches("tum_vi", imu["accelerometer_noise_density"].as<double>(),
                     imu["gyroscope_noise_density"].as<double>(), imu["accelerometer_random_walk"].as<double>(),
                     imu["gyroscope_random_walk"].as<double>());
  EXPECT_EQ(loadCalibration(compose("tum_vi")).imu.rate_hz, imu["update_rate"].as<double>());
  EXPECT_EQ(compose("tum_vi").reader.topics.imu, imu["rostopic"].as<std::string>());
}

}  // namespace
}  // namespace dlvins
