#pragma once
/// \file
/// The real EuRoC clip's stereo calibration for tests that check keypoints and matches against
/// epipolar geometry (../shared/data/euroc_MH_01_easy_clip/mav0/cam{0,1}/sensor.yaml).

#include <filesystem>

#include <Eigen/Core>

#include "dlvins/camera/camera_yaml.h"
#include "dlvins/core/se3.h"

namespace dlvins::testing {

/// ../shared/data/euroc_MH_01_easy_clip/mav0.
std::filesystem::path eurocClipMav0();

struct EurocStereo {
  camera::CameraCalibration cam0, cam1;
  SE3 T_C0_C1;
  /// Essential matrix [t]x R of T_C0_C1: x0^T E x1 = 0 for normalized points of one scene point.
  Eigen::Matrix3d E;
};

EurocStereo loadEurocStereo();

}  // namespace dlvins::testing
