#pragma once
/// \file
/// Trajectory alignment: Umeyama SE(3) / Sim(3) (as evo's `umeyama_alignment`), position + yaw
/// (4-DoF, the alignment VIO evaluations use: gravity is observable, yaw and position are not), none.

#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "dlvins/core/se3.h"

namespace dlvins::eval {

enum class AlignMode { None, SE3, Sim3, PosYaw };

/// "none", "se3", "sim3", "posyaw"; InputError (field "--align") otherwise.
AlignMode parseAlignMode(std::string_view name);
std::string_view alignModeName(AlignMode mode);

/// p_gt ~= scale * R * p_est + t.
struct Similarity {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double scale = 1.0;

  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return scale * (R * p) + t; }
  /// Applies to a pose as evo does: position scaled then transformed, orientation rotated.
  SE3 apply(const SE3& T) const { return {R * T.rotation(), apply(T.translation())}; }
};

/// Least-squares alignment of `est` onto `gt` (3xN each, column k corresponds). Returns nullopt
/// (with `why`) when it is degenerate: fewer than 2 points, or a covariance of rank < 2 for
/// SE3/Sim3 (evo's condition), or zero spread for Sim3.
std::optional<Similarity> align(AlignMode mode, const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt,
                                std::string* why = nullptr);

}  // namespace dlvins::eval
