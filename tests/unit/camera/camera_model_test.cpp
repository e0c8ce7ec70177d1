// Camera models: round trips over the whole image, analytic vs numeric Jacobians, parity with
// OpenCV's own implementations of the same models (cv::projectPoints, cv::fisheye, cv::omnidir),
// domain limits and parameter validation.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/core.hpp>

#include "dlvins/camera/camera_model.h"
#include "dlvins/camera/equidistant.h"
#include "dlvins/camera/mei.h"
#include "dlvins/camera/pinhole_radtan.h"
#include "dlvins/core/error.h"

namespace dlvins::camera {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

/// A model with the largest off-axis angle (radians) used to draw random test points.
struct ModelCase {
  std::string label;
  std::string name;
  int width;
  int height;
  std::vector<double> parameters;
  double max_test_angle;
};

// EuRoC MH_01 cam0 (the real sensor.yaml).
const ModelCase kEuroc{"euroc_cam0_radtan",
                       "pinhole-radtan",
                       752,
                       480,
                       {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05},
                       60.0 * std::numbers::pi / 180.0};
// EuRoC cam0 with an OpenCV-style k3 added.
const ModelCase kEurocK3{
    "radtan_k3",
    "pinhole-radtan",
    752,
    480,
    {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, -0.0021},
    60.0 * std::numbers::pi / 180.0};
// TUM-VI cam0 (512x512 KB4 fisheye, ~195 degree field of view).
const ModelCase kTumVi{"tumvi_cam0_kb4",
                       "equidistant",
                       512,
                       512,
                       {190.978, 190.973, 254.932, 256.897, 0.00348239, 0.000715035, -0.00205324, 0.000202937},
                       110.0 * std::numbers::pi / 180.0};
// A catadioptric-like MEI camera (xi > 1) with a small radial-tangential distortion.
const ModelCase kMei{"mei_xi1.5",
                     "mei",
                     752,
                     480,
                     {1.5, 750.0, 750.0, 376.0, 240.0, -0.05, 0.01, 0.0003, -0.0002},
                     120.0 * std::numbers::pi / 180.0};
// MEI with xi < 1 (typical wide-angle fit).
const ModelCase kMeiSmallXi{"mei_xi0.8",
                            "mei",
                            640,
                            480,
                            {0.8, 480.0, 482.0, 321.0, 239.0, -0.12, 0.03, -0.0004, 0.0005},
                            110.0 * std::numbers::pi / 180.0};

void PrintTo(const ModelCase& c, std::ostream* os) { *os << c.label; }

std::unique_ptr<CameraModel> make(const ModelCase& c) {
  return makeCameraModel(c.name, c.width, c.height, c.parameters);
}

/// Random points with an off-axis angle up to `max_angle`, at depths 0.2 .. 20 m.
std::vector<Vector3d> randomPoints(double max_angle, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Vector3d> points;
  const double cos_max = std::cos(max_angle);
  for (int i = 0; i < count; ++i) {
    // Uniform on the spherical cap around +z.
    const double z = 1.0 - unit(rng) * (1.0 - cos_max);
    const double phi = 2.0 * std::numbers::pi * unit(rng);
    const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double depth = 0.2 + 19.8 * unit(rng);
    points.emplace_back(depth * Vector3d(s * std::cos(phi), s * std::sin(phi), z));
  }
  // On and next to the optical axis (the equidistant model's r -> 0 branch).
  points.emplace_back(0.0, 0.0, 2.0);
  points.emplace_back(1e-12, -2e-12, 1.0);
  points.emplace_back(1e-7, 2e-7, 3.0);
  return points;
}

/// Pixels on a grid over the whole image, borders included (about `step` px apart).
std::vector<Vector2d> pixelGrid(int width, int height, double step) {
  std::vector<Vector2d> pixels;
  const int nu = static_cast<int>(std::ceil((width - 1) / step));
  const int nv = static_cast<int>(std::ceil((height - 1) / step));
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i)
      pixels.emplace_back((width - 1) * static_cast<double>(i) / nu, (height - 1) * static_cast<double>(j) / nv);
  return pixels;
}

void report(const std::string& what, double value, const std::string& unit) {
  std::cout << "[  METRIC  ] " << what << " = " << value << " " << unit << "\n";
  ::testing::Test::RecordProperty(what, std::to_string(value));
}

class CameraModelTest : public ::testing::TestWithParam<ModelCase> {};

TEST_P(CameraModelTest, PixelGridRoundTripOverWholeImage) {
  const auto model = make(GetParam());
  double max_err = 0.0;
  int count = 0;
  for (const Vector2d& uv : pixelGrid(model->width(), model->height(), 4.0)) {
    Vector3d bearing;
    ASSERT_TRUE(model->unproject(uv, bearing)) << "pixel " << uv.transpose();
    EXPECT_NEAR(bearing.norm(), 1.0, 1e-14);
    Vector2d uv2;
    ASSERT_TRUE(model->project(bearing, uv2)) << "pixel " << uv.transpose();
    // Projection is scale invariant: a far point along the bearing lands on the same pixel.
    Vector2d uv3;
    ASSERT_TRUE(model->project(7.5 * bearing, uv3));
    max_err = std::max({max_err, (uv2 - uv).norm(), (uv3 - uv).norm()});
    ++count;
  }
  report(GetParam().label + "_pixel_round_trip_max_px", max_err, "px");
  EXPECT_GT(count, 5000);
  EXPECT_LT(max_err, 1e-9);
}

TEST_P(CameraModelTest, PointRoundTripGivesUnitBearing) {
  const auto model = make(GetParam());
  double max_err = 0.0;
  int count = 0;
  for (const Vector3d& p : randomPoints(GetParam().max_test_angle, 4000, 7)) {
    Vector2d uv;
    ASSERT_TRUE(model->project(p, uv)) << "point " << p.transpose();
    Vector3d bearing;
    ASSERT_TRUE(model->unproject(uv, bearing)) << "point " << p.transpose() << " pixel " << uv.transpose();
    max_err = std::max(max_err, (bearing - p.normalized()).norm());
    ++count;
  }
  report(GetParam().label + "_bearing_round_trip_max", max_err, "(unit vector)");
  EXPECT_LT(max_err, 1e-12);
}

TEST_P(CameraModelTest, AnalyticJacobianMatchesCentralDifferences) {
  const auto model = make(GetParam());
  double max_rel = 0.0;
  for (const Vector3d& p : randomPoints(GetParam().max_test_angle, 1000, 11)) {
    Vector2d uv;
    Eigen::Matrix<double, 2, 3> J;
    ASSERT_TRUE(model->project(p, uv, &J));
    Vector2d uv_no_jacobian;
    ASSERT_TRUE(model->project(p, uv_no_jacobian));
    EXPECT_EQ(uv, uv_no_jacobian);
    Eigen::Matrix<double, 2, 3> J_numeric;
    const double h = 1e-5 * p.norm();
    for (int k = 0; k < 3; ++k) {
      Vector3d plus = p;
      Vector3d minus = p;
      plus[k] += h;
      minus[k] -= h;
      Vector2d uv_plus;
      Vector2d uv_minus;
      ASSERT_TRUE(model->project(plus, uv_plus));
      ASSERT_TRUE(model->project(minus, uv_minus));
      J_numeric.col(k) = (uv_plus - uv_minus) / (2.0 * h);
    }
    const double rel = (J - J_numeric).cwiseAbs().maxCoeff() / J.cwiseAbs().maxCoeff();
    max_rel = std::max(max_rel, rel);
    EXPECT_LT(rel, 1e-6) << "point " << p.transpose() << "\nanalytic\n" << J << "\nnumeric\n" << J_numeric;
  }
  report(GetParam().label + "_jacobian_max_relative_error", max_rel, "");
}

TEST_P(CameraModelTest, ParametersCloneAndRegistryAgree) {
  const ModelCase& c = GetParam();
  const auto model = make(c);
  EXPECT_EQ(model->modelName(), c.name);
  EXPECT_EQ(model->width(), c.width);
  EXPECT_EQ(model->height(), c.height);
  EXPECT_EQ(model->parameters(), c.parameters);
  const auto copy = model->clone();
  ASSERT_NE(copy.get(), model.get());
  EXPECT_EQ(copy->modelName(), model->modelName());
  EXPECT_EQ(copy->parameters(), model->parameters());
  const Vector3d p(0.3, -0.2, 1.7);
  Vector2d a;
  Vector2d b;
  ASSERT_TRUE(model->project(p, a));
  ASSERT_TRUE(copy->project(p, b));
  EXPECT_EQ(a, b);
}

INSTANTIATE_TEST_SUITE_P(Models, CameraModelTest, ::testing::Values(kEuroc, kEurocK3, kTumVi, kMei, kMeiSmallXi),
                         [](const ::testing::TestParamInfo<ModelCase>& param_info) {
                           std::string name = param_info.param.label;
                           for (char& ch : name)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return name;
                         });

// ---------------------------------------------------------------------------------------------
// Parity with OpenCV (an independent implementation of the same models).

cv::Matx33d cameraMatrix(double fx, double fy, double cx, double cy) { return {fx, 0, cx, 0, fy, cy, 0, 0, 1}; }

std::vector<cv::Point3d> toCv(const std::vector<Vector3d>& points) {
  std::vector<cv::Point3d> out;
  for (const auto& p : points) out.emplace_back(p.x(), p.y(), p.z());
  return out;
}

double maxProjectionDifference(const CameraModel& model, const std::vector<Vector3d>& points,
                               const std::vector<cv::Point2d>& cv_pixels) {
  double max_err = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    Vector2d uv;
    EXPECT_TRUE(model.project(points[i], uv)) << points[i].transpose();
    max_err = std::max(max_err, (uv - Vector2d(cv_pixels[i].x, cv_pixels[i].y)).norm());
  }
  return max_err;
}

TEST(OpenCvParity, PinholeRadtanProjectMatchesCvProjectPoints) {
  for (const ModelCase& c : {kEuroc, kEurocK3}) {
    const auto model = make(c);
    const auto& p = c.parameters;
    const std::vector<Vector3d> points = randomPoints(55.0 * std::numbers::pi / 180.0, 2000, 3);
    std::vector<cv::Point2d> cv_pixels;
    const std::vector<double> D(p.begin() + 4, p.end());  // k1 k2 p1 p2 [k3]
    cv::projectPoints(toCv(points), cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cameraMatrix(p[0], p[1], p[2], p[3]), D,
                      cv_pixels);
    const double max_err = maxProjectionDifference(*model, points, cv_pixels);
    report(c.label + "_vs_cv_projectPoints_max_px", max_err, "px");
    EXPECT_LT(max_err, 1e-9);
  }
}

TEST(OpenCvParity, PinholeRadtanUnprojectMatchesCvUndistortPoints) {
  for (const ModelCase& c : {kEuroc, kEurocK3}) {
    const auto model = make(c);
    const auto& p = c.parameters;
    const std::vector<Vector2d> grid = pixelGrid(c.width, c.height, 8.0);
    std::vector<cv::Point2d> pixels;
    for (const auto& uv : grid) pixels.emplace_back(uv.x(), uv.y());
    std::vector<cv::Point2d> normalized;
    const std::vector<double> D(p.begin() + 4, p.end());
    // OpenCV iterates a fixed-point scheme; give it enough iterations to reach full precision.
    cv::undistortPoints(pixels, normalized, cameraMatrix(p[0], p[1], p[2], p[3]), D, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 1000, 1e-13));
    double max_err = 0.0;
    for (std::size_t i = 0; i < grid.size(); ++i) {
      Vector3d bearing;
      ASSERT_TRUE(model->unproject(grid[i], bearing));
      const Vector2d ours = bearing.head<2>() / bearing.z();
      max_err = std::max(max_err, (ours - Vector2d(normalized[i].x, normalized[i].y)).norm());
    }
    // In pixels at the focal length, to compare with the projection parity.
    report(c.label + "_vs_cv_undistortPoints_max_px", max_err * p[0], "px");
    EXPECT_LT(max_err * p[0], 1e-8);
  }
}

TEST(OpenCvParity, EquidistantProjectMatchesCvFisheye) {
  const auto model = make(kTumVi);
  const auto& p = kTumVi.parameters;
  // cv::fisheye computes theta = atan(r / z): only defined in front of the camera.
  const std::vector<Vector3d> points = randomPoints(85.0 * std::numbers::pi / 180.0, 2000, 5);
  std::vector<cv::Point2d> cv_pixels;
  cv::fisheye::projectPoints(toCv(points), cv_pixels, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                             cameraMatrix(p[0], p[1], p[2], p[3]), cv::Vec4d(p[4], p[5], p[6], p[7]));
  const double max_err = maxProjectionDifference(*model, points, cv_pixels);
  report("tumvi_kb4_vs_cv_fisheye_projectPoints_max_px", max_err, "px");
  EXPECT_LT(max_err, 1e-9);
}

TEST(OpenCvParity, EquidistantUnprojectMatchesCvFisheyeUndistortPoints) {
  const auto model = make(kTumVi);
  const auto& p = kTumVi.parameters;
  std::vector<Vector2d> grid;
  std::vector<cv::Point2d> pixels;
  for (const Vector2d& uv : pixelGrid(kTumVi.width, kTumVi.height, 4.0)) {
    Vector3d bearing;
    ASSERT_TRUE(model->unproject(uv, bearing));
    // OpenCV returns x/z, so compare where the ray is well in front of the camera (< 75 deg).
    if (bearing.z() < std::cos(75.0 * std::numbers::pi / 180.0)) continue;
    grid.push_back(uv);
    pixels.emplace_back(uv.x(), uv.y());
  }
  ASSERT_GT(grid.size(), 5000u);
  std::vector<cv::Point2d> normalized;
  cv::fisheye::undistortPoints(pixels, normalized, cameraMatrix(p[0], p[1], p[2], p[3]),
                               cv::Vec4d(p[4], p[5], p[6], p[7]), cv::noArray(), cv::noArray(),
                               cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-15));
  double max_err = 0.0;
  for (std::size_t i = 0; i < grid.size(); ++i) {
    Vector3d bearing;
    ASSERT_TRUE(model->unproject(grid[i], bearing));
    const Vector3d cv_bearing = Vector3d(normalized[i].x, normalized[i].y, 1.0).normalized();
    max_err = std::max(max_err, (bearing - cv_bearing).norm());
  }
  report("tumvi_kb4_vs_cv_fisheye_undistortPoints_max", max_err, "(unit vector)");
  EXPECT_LT(max_err, 1e-9);
}

TEST(OpenCvParity, MeiProjectMatchesCvOmnidir) {
  for (const ModelCase& c : {kMei, kMeiSmallXi}) {
    const auto model = make(c);
    const auto& p = c.parameters;
    const std::vector<Vector3d> points = randomPoints(c.max_test_angle, 2000, 9);
    std::vector<cv::Point2d> cv_pixels;
    cv::omnidir::projectPoints(toCv(points), cv_pixels, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                               cameraMatrix(p[1], p[2], p[3], p[4]), p[0], cv::Vec4d(p[5], p[6], p[7], p[8]));
    const double max_err = maxProjectionDifference(*model, points, cv_pixels);
    report(c.label + "_vs_cv_omnidir_projectPoints_max_px", max_err, "px");
    EXPECT_LT(max_err, 1e-9);
  }
}

TEST(OpenCvParity, MeiUnprojectMatchesCvOmnidirUndistortPoints) {
  for (const ModelCase& c : {kMei, kMeiSmallXi}) {
    const auto model = make(c);
    const auto& p = c.parameters;
    std::vector<Vector2d> grid;
    std::vector<cv::Point2d> pixels;
    for (const Vector2d& uv : pixelGrid(c.width, c.height, 8.0)) {
      Vector3d bearing;
      ASSERT_TRUE(model->unproject(uv, bearing));
      // OpenCV 4.6 returns the perspective point x_s / z_s: compare well in front of the camera.
      if (bearing.z() < 0.2) continue;
      grid.push_back(uv);
      pixels.emplace_back(uv.x(), uv.y());
    }
    ASSERT_GT(grid.size(), 3000u);
    std::vector<cv::Point2d> normalized;
    cv::omnidir::undistortPoints(pixels, normalized, cameraMatrix(p[1], p[2], p[3], p[4]),
                                 cv::Vec4d(p[5], p[6], p[7], p[8]), cv::Matx<double, 1, 1>(p[0]), cv::noArray());
    double max_err = 0.0;
    for (std::size_t i = 0; i < grid.size(); ++i) {
      Vector3d bearing;
      ASSERT_TRUE(model->unproject(grid[i], bearing));
      const Vector3d cv_bearing = Vector3d(normalized[i].x, normalized[i].y, 1.0).normalized();
      max_err = std::max(max_err, (bearing - cv_bearing).norm());
    }
    // OpenCV stops after 20 fixed-point steps; with this mild distortion that is converged.
    report(c.label + "_vs_cv_omnidir_undistortPoints_max", max_err, "(unit vector)");
    EXPECT_LT(max_err, 1e-12);
  }
}

// ---------------------------------------------------------------------------------------------
// Domain limits.

TEST(PinholeRadtan, RejectsPointsBehindOrOnTheCameraPlane) {
  const auto model = make(kEuroc);
  Vector2d uv;
  EXPECT_FALSE(model->project(Vector3d(0.1, 0.2, -1.0), uv));
  EXPECT_FALSE(model->project(Vector3d(0.1, 0.2, 0.0), uv));
  EXPECT_FALSE(model->project(Vector3d(0.0, 0.0, 0.0), uv));
  EXPECT_FALSE(model->project(Vector3d(std::nan(""), 0.0, 1.0), uv));
  EXPECT_TRUE(model->project(Vector3d(0.1, 0.2, 1e-3), uv));
}

TEST(PinholeRadtan, RejectsPointsBeyondTheFoldOfTheRadialDistortion) {
  // r (1 + k1 r^2) with k1 = -0.5 increases only up to r^2 = 1 / (3 * 0.5).
  const auto model = makeCameraModel("pinhole-radtan", 640, 480, {400, 400, 320, 240, -0.5, 0, 0, 0});
  const double r_max = std::sqrt(1.0 / 1.5);
  Vector2d uv;
  EXPECT_TRUE(model->project(Vector3d(0.99 * r_max, 0.0, 1.0), uv));
  EXPECT_FALSE(model->project(Vector3d(1.01 * r_max, 0.0, 1.0), uv));
  // The distorted radius at the fold is the largest one the model can produce.
  const double rd_max = r_max * (1.0 - 0.5 * r_max * r_max);
  Vector3d bearing;
  const Vector2d inside(320 + 400 * 0.99 * rd_max, 240);
  ASSERT_TRUE(model->unproject(inside, bearing));
  EXPECT_LT(bearing.x() / bearing.z(), r_max);  // the branch before the fold
  ASSERT_TRUE(model->project(bearing, uv));
  EXPECT_NEAR((uv - inside).norm(), 0.0, 1e-9);
  EXPECT_FALSE(model->unproject(Vector2d(320 + 400 * 1.01 * rd_max, 240), bearing));
}

TEST(Equidistant, ImagesPointsBeyond90DegreesAndRejectsTheBackAxis) {
  const auto model = make(kTumVi);
  auto* kb4 = dynamic_cast<const Equidistant*>(model.get());
  ASSERT_NE(kb4, nullptr);
  EXPECT_DOUBLE_EQ(kb4->maxTheta(), std::numbers::pi);  // TUM-VI's polynomial is monotonic
  Vector2d uv;
  const double theta = 95.0 * std::numbers::pi / 180.0;
  EXPECT_TRUE(model->project(Vector3d(std::sin(theta), 0.0, std::cos(theta)), uv));
  EXPECT_GT(uv.x(), kTumVi.parameters[2]);
  EXPECT_FALSE(model->project(Vector3d(0.0, 0.0, -1.0), uv));
  EXPECT_FALSE(model->project(Vector3d(0.0, 0.0, 0.0), uv));
}

TEST(Equidistant, RejectsAnglesBeyondTheMonotonicRangeOfThePolynomial) {
  // theta_d = theta (1 - 0.2 theta^2): d/dtheta = 1 - 0.6 theta^2 = 0 at theta = sqrt(1 / 0.6).
  const auto model = makeCameraModel("equidistant", 640, 480, {300, 300, 320, 240, -0.2, 0, 0, 0});
  const double theta_max = std::sqrt(1.0 / 0.6);
  EXPECT_NEAR(dynamic_cast<const Equidistant&>(*model).maxTheta(), theta_max, 1e-12);
  Vector2d uv;
  EXPECT_TRUE(model->project(Vector3d(std::sin(0.99 * theta_max), 0.0, std::cos(0.99 * theta_max)), uv));
  EXPECT_FALSE(model->project(Vector3d(std::sin(1.01 * theta_max), 0.0, std::cos(1.01 * theta_max)), uv));
  const double theta_d_max = theta_max * (1.0 - 0.2 * theta_max * theta_max);
  Vector3d bearing;
  EXPECT_TRUE(model->unproject(Vector2d(320 + 300 * 0.99 * theta_d_max, 240), bearing));
  EXPECT_FALSE(model->unproject(Vector2d(320 + 300 * 1.01 * theta_d_max, 240), bearing));
}

TEST(Mei, RejectsPointsWhereTheUnifiedProjectionIsUndefined) {
  // xi < 1: z + xi |p| must be > 0, i.e. the angle from the axis below acos(-xi).
  const auto small = make(kMeiSmallXi);
  const double limit_small = std::acos(-0.8);
  Vector2d uv;
  EXPECT_TRUE(small->project(Vector3d(std::sin(limit_small - 0.02), 0.0, std::cos(limit_small - 0.02)), uv));
  EXPECT_FALSE(small->project(Vector3d(std::sin(limit_small + 0.02), 0.0, std::cos(limit_small + 0.02)), uv));
  EXPECT_FALSE(small->project(Vector3d(0.0, 0.0, -1.0), uv));
  // xi > 1: z + xi |p| > 0 always, but the sphere-to-plane map folds at z_s = -1 / xi.
  const auto large = make(kMei);
  const double limit_large = std::acos(-1.0 / 1.5);
  EXPECT_TRUE(large->project(Vector3d(std::sin(limit_large - 0.02), 0.0, std::cos(limit_large - 0.02)), uv));
  EXPECT_FALSE(large->project(Vector3d(std::sin(limit_large + 0.02), 0.0, std::cos(limit_large + 0.02)), uv));
  EXPECT_FALSE(large->project(Vector3d(0.0, 0.0, 0.0), uv));
  // The image of the fold, |m|^2 = 1 / (xi^2 - 1), cannot be unprojected past it.
  const auto undistorted = makeCameraModel("mei", 752, 480, {1.5, 750, 750, 376, 240, 0, 0, 0, 0});
  const double m_max = 1.0 / std::sqrt(1.5 * 1.5 - 1.0);
  Vector3d bearing;
  EXPECT_TRUE(undistorted->unproject(Vector2d(376 + 750 * 0.999 * m_max, 240), bearing));
  EXPECT_FALSE(undistorted->unproject(Vector2d(376 + 750 * 1.001 * m_max, 240), bearing));
}

TEST(CameraModel, InImageUsesPixelCentresAndBorder) {
  const auto model = make(kEuroc);
  EXPECT_TRUE(model->inImage(Vector2d(0.0, 0.0)));
  EXPECT_TRUE(model->inImage(Vector2d(751.0, 479.0)));
  EXPECT_FALSE(model->inImage(Vector2d(-0.01, 10.0)));
  EXPECT_FALSE(model->inImage(Vector2d(751.01, 10.0)));
  EXPECT_FALSE(model->inImage(Vector2d(10.0, 479.5)));
  EXPECT_TRUE(model->inImage(Vector2d(5.0, 5.0), 5.0));
  EXPECT_FALSE(model->inImage(Vector2d(4.9, 5.0), 5.0));
  EXPECT_FALSE(model->inImage(Vector2d(746.5, 5.0), 5.0));
}

// ---------------------------------------------------------------------------------------------
// Registry and validation.

TEST(CameraModelRegistry, NamesTheThreeModels) {
  EXPECT_EQ(cameraModelNames(), (std::vector<std::string>{"pinhole-radtan", "equidistant", "mei"}));
}

void expectInputError(const std::string& name, int width, int height, const std::vector<double>& parameters,
                      const std::string& field, const std::string& what_fragment) {
  try {
    (void)makeCameraModel(name, width, height, parameters);
    ADD_FAILURE() << name << ": no InputError for " << what_fragment;
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().field, field) << e.what();
    EXPECT_NE(std::string(e.what()).find(what_fragment), std::string::npos) << e.what();
  }
}

TEST(CameraModelRegistry, RejectsInvalidParametersWithInputError) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  expectInputError("pinhole-radtan", 752, 480, {458, 457, 367, 248, 0, 0, 0}, "parameters", "got 7");
  expectInputError("pinhole-radtan", 752, 480, {458, 457, 367, 248, 0, 0, 0, 0, 0, 0}, "parameters", "got 10");
  expectInputError("pinhole-radtan", 752, 480, {0, 457, 367, 248, 0, 0, 0, 0}, "parameters", "focal");
  expectInputError("pinhole-radtan", 752, 480, {458, -1, 367, 248, 0, 0, 0, 0}, "parameters", "focal");
  expectInputError("pinhole-radtan", 752, 480, {458, 457, nan, 248, 0, 0, 0, 0}, "parameters", "not finite");
  expectInputError("equidistant", 512, 512, {190, 190, 254, 256, 0, 0, 0}, "parameters", "got 7");
  expectInputError("equidistant", 512, 512, {190, 190, 254, 256, 0, inf, 0, 0}, "parameters", "not finite");
  expectInputError("equidistant", 512, 512, {nan, 190, 254, 256, 0, 0, 0, 0}, "parameters", "not finite");
  expectInputError("mei", 752, 480, {750, 750, 376, 240, 0, 0, 0, 0}, "parameters", "got 8");
  expectInputError("mei", 752, 480, {1.5, 750, 0, 376, 240, 0, 0, 0, 0}, "parameters", "focal");
  expectInputError("mei", 752, 480, {-0.1, 750, 750, 376, 240, 0, 0, 0, 0}, "parameters", "xi");
  expectInputError("pinhole-radtan", 0, 480, {458, 457, 367, 248, 0, 0, 0, 0}, "width", "width");
  expectInputError("mei", 752, -1, {1.5, 750, 750, 376, 240, 0, 0, 0, 0}, "height", "height");
  expectInputError("kannala-brandt", 752, 480, {458, 457, 367, 248, 0, 0, 0, 0}, "model", "kannala-brandt");
  // The model classes validate too (they are public).
  EXPECT_THROW(PinholeRadtan(752, 480, {458, 457, 367}), InputError);
  EXPECT_THROW(Equidistant(512, 512, {190, 190, 254, 256, 0, 0, 0, inf}), InputError);
  EXPECT_THROW(Mei(752, 480, {1.5, 750, -750, 376, 240, 0, 0, 0, 0}), InputError);
}

}  // namespace
}  // namespace dlvins::camera
