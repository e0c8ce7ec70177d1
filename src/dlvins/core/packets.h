#pragma once
/// \file
/// Typed measurement packets that cross module boundaries.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/image.h"
#include "dlvins/core/timestamp.h"

namespace dlvins {

/// One IMU reading in the IMU frame: angular velocity [rad/s] and specific force [m/s^2].
struct ImuSample {
  Timestamp t_ns = 0;
  Eigen::Vector3d gyr = Eigen::Vector3d::Zero();
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
};

/// Synchronized images of all cameras at one instant; images[i] belongs to camera i.
struct ImageFrame {
  Timestamp t_ns = 0;
  std::uint64_t seq = 0;  ///< 0-based index among the frames the reader emitted
  std::vector<LazyImage> images;
};

}  // namespace dlvins
