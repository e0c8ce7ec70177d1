#pragma once
/// \file
/// Absolute trajectory error (evo's APE w.r.t. the translation part) with the paper's failure rule.

#include <string>
#include <vector>

#include "dlvins/eval/alignment.h"
#include "dlvins/eval/association.h"
#include "dlvins/eval/stats.h"
#include "dlvins/io/trajectory.h"

namespace dlvins::eval {

struct AteOptions {
  AlignMode align = AlignMode::SE3;
  AssociationOptions association;
  /// Align on the first n associated poses only (evo's --n_to_align); <= 0 means all.
  int n_align = 0;
  /// A run has failed when its RMSE exceeds this fraction of the ground-truth path length [-].
  double fail_fraction_of_path = 0.05;
  /// ... or when fewer poses than this could be associated.
  std::size_t min_pairs = 5;
};

struct AteResult {
  std::size_t pairs = 0;
  ErrorStats stats;            ///< of the per-pose position errors [m]
  double scale = 1.0;          ///< Sim3 scale (1 otherwise)
  Similarity alignment;        ///< applied to the estimate
  double gt_length_m = 0.0;    ///< ground-truth path length over the associated span [m]
  bool failed = false;
  std::string failure_reason;  ///< empty unless failed
  // Per associated pose, in association order (for plots and further analysis):
  std::vector<Timestamp> stamps;             ///< ground-truth stamps
  std::vector<Eigen::Vector3d> gt_positions;
  std::vector<Eigen::Vector3d> est_aligned;  ///< aligned estimate positions
  std::vector<double> errors;                ///< |gt - est_aligned| [m]
};

/// Associates, aligns and measures. Never throws for bad estimates: an empty overlap, too few
/// pairs, a degenerate alignment or non-finite errors give failed = true with a reason.
AteResult computeAte(const io::Trajectory& gt, const io::Trajectory& est, const AteOptions& options = {});

/// Aligns `est` (all its poses) onto `gt` with the similarity found on the associated poses.
io::Trajectory applyAlignment(const io::Trajectory& est, const Similarity& alignment);

}  // namespace dlvins::eval
