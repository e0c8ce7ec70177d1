#pragma once
/// \file
/// A stamped pose sequence T_W_B(t), optionally with velocities and IMU biases (ASL 17-column GT).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/se3.h"
#include "dlvins/core/timestamp.h"

namespace dlvins::io {

/// Full navigation state columns of an ASL ground truth (v, b_w, b_a), when present.
struct StateColumns {
  std::vector<Eigen::Vector3d> velocity;    ///< v_W [m/s]
  std::vector<Eigen::Vector3d> gyro_bias;   ///< b_w [rad/s]
  std::vector<Eigen::Vector3d> accel_bias;  ///< b_a [m/s^2]
};

struct Trajectory {
  std::vector<Timestamp> stamps;  ///< increasing (repeats only if read with allow_duplicate_stamps); index files: 0, 1, 2, ...
  /// Stamps as double seconds exactly as evo parses the file's text (TUM: the decimal string to the
  /// nearest double). Association compares these, so pairs match evo's bit for bit. Empty for
  /// trajectories made in memory: then seconds(i) is stamps[i] / 1e9 (evo's ASL rule).
  std::vector<double> stamps_s;
  std::vector<SE3> poses;         ///< T_W_B per stamp
  /// False for position-only files (t x y z): orientations are identity and carry no information.
  bool has_orientation = true;
  /// True for files without time (KITTI): stamps are pose indices and association is by index.
  bool index_stamps = false;
  std::optional<StateColumns> states;
  /// Rotation blocks exactly as read, when the file stores matrices (KITTI writes them with
  /// ~1e-7 non-orthonormality; `poses` holds the nearest rotation). evo computes relative poses
  /// from the raw matrices, so RPE uses these to match it. Empty otherwise.
  std::vector<Eigen::Matrix3d> raw_rotations;
  std::string source;      ///< file it came from, for messages
  std::vector<int> lines;  ///< 1-based line of each pose in `source` (empty when made in memory)

  /// Stamp i in seconds as evo sees it (see stamps_s).
  double seconds(std::size_t i) const {
    return stamps_s.empty() ? static_cast<double>(stamps[i]) / 1e9 : stamps_s[i];
  }
  std::size_t size() const { return poses.size(); }
  bool empty() const { return poses.empty(); }
  /// Poses whose index is in `ids` (in that order), keeping states and flags.
  Trajectory subset(const std::vector<std::size_t>& ids) const;
  /// Pose i as the 4x4 matrix evo works with (raw rotation block when there is one).
  Eigen::Matrix4d matrix(std::size_t i) const;
  /// Positions as a 3xN matrix.
  Eigen::Matrix3Xd positions() const;
  /// Sum of distances between consecutive positions [m].
  double pathLength() const;
  /// Path length between the poses nearest to [t_begin, t_end] [m].
  double pathLength(Timestamp t_begin, Timestamp t_end) const;
};

}  // namespace dlvins::io
