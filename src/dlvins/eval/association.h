#pragma once
/// \file
/// Timestamp association of an estimate with a reference, as evo's `associate_trajectories`
/// (nearest_time): every pose of the shorter trajectory takes the nearest stamp of the longer one
/// (first on ties) if it is within max_diff; the offset is added to the estimate's stamps.

#include <cstddef>
#include <vector>

#include "dlvins/io/trajectory.h"

namespace dlvins::eval {

struct AssociationOptions {
  double max_diff_s = 0.01;  ///< largest accepted |t_gt - (t_est + offset)| [s] (evo's --t_max_diff)
  double offset_s = 0.0;     ///< added to the estimate's stamps [s] (evo's --t_offset)
};

/// Matched index pairs: gt.poses[gt_ids[k]] goes with est.poses[est_ids[k]].
struct Association {
  std::vector<std::size_t> gt_ids;
  std::vector<std::size_t> est_ids;
  std::size_t size() const { return gt_ids.size(); }
};

/// Index-stamped (KITTI) trajectories are associated by index instead (evo: same length required;
/// here the common prefix). The result may be empty; callers decide whether that is an error.
Association associate(const io::Trajectory& gt, const io::Trajectory& est, const AssociationOptions& options = {});

}  // namespace dlvins::eval
