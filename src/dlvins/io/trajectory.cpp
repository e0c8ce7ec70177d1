#include "dlvins/io/trajectory.h"

#include <algorithm>

namespace dlvins::io {

Trajectory Trajectory::subset(const std::vector<std::size_t>& ids) const {
  Trajectory out;
  out.has_orientation = has_orientation;
  out.index_stamps = index_stamps;
  out.source = source;
  out.stamps.reserve(ids.size());
  out.poses.reserve(ids.size());
  if (states) out.states.emplace();
  for (const std::size_t i : ids) {
    out.stamps.push_back(stamps[i]);
    out.poses.push_back(poses[i]);
    if (!stamps_s.empty()) out.stamps_s.push_back(stamps_s[i]);
    if (!raw_rotations.empty()) out.raw_rotations.push_back(raw_rotations[i]);
    if (!lines.empty()) out.lines.push_back(lines[i]);
    if (states) {
      out.states->velocity.push_back(states->velocity[i]);
      out.states->gyro_bias.push_back(states->gyro_bias[i]);
      out.states->accel_bias.push_back(states->accel_bias[i]);
    }
  }
  return out;
}

Eigen::Matrix4d Trajectory::matrix(std::size_t i) const {
  Eigen::Matrix4d T = poses[i].matrix();
  if (!raw_rotations.empty()) T.topLeftCorner<3, 3>() = raw_rotations[i];
  return T;
}

Eigen::Matrix3Xd Trajectory::positions() const {
  Eigen::Matrix3Xd p(3, static_cast<Eigen::Index>(poses.size()));
  for (std::size_t i = 0; i < poses.size(); ++i) p.col(static_cast<Eigen::Index>(i)) = poses[i].translation();
  return p;
}

double Trajectory::pathLength() const {
  double length = 0.0;
  for (std::size_t i = 1; i < poses.size(); ++i) length += (poses[i].translation() - poses[i - 1].translation()).norm();
  return length;
}

double Trajectory::pathLength(Timestamp t_begin, Timestamp t_end) const {
  const auto first = std::lower_bound(stamps.begin(), stamps.end(), t_begin);
  const auto last = std::upper_bound(stamps.begin(), stamps.end(), t_end);
  double length = 0.0;
  for (auto it = first; it != last && it + 1 != last; ++it) {
    const auto i = static_cast<std::size_t>(it - stamps.begin());
    length += (poses[i + 1].translation() - poses[i].translation()).norm();
  }
  return length;
}

}  // namespace dlvins::io
