#include "dlvins/eval/ate.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace dlvins::eval {

io::Trajectory applyAlignment(const io::Trajectory& est, const Similarity& alignment) {
  io::Trajectory out = est;
  for (auto& T : out.poses) T = alignment.apply(T);
  for (auto& R : out.raw_rotations) R = alignment.R * R;
  return out;
}

AteResult computeAte(const io::Trajectory& gt, const io::Trajectory& est, const AteOptions& options) {
  AteResult r;
  const Association a = associate(gt, est, options.association);
  r.pairs = a.size();
  if (r.pairs == 0) {
    r.failed = true;
    r.failure_reason = fmt::format("no associated poses (max diff {} s, offset {} s)", options.association.max_diff_s,
                                   options.association.offset_s);
    return r;
  }
  const io::Trajectory g = gt.subset(a.gt_ids);
  const io::Trajectory e = est.subset(a.est_ids);
  r.gt_length_m = gt.pathLength(g.stamps.front(), g.stamps.back());

  const Eigen::Matrix3Xd pg = g.positions();
  const Eigen::Matrix3Xd pe = e.positions();
  const auto n = static_cast<Eigen::Index>(options.n_align > 0 ? std::min<std::size_t>(options.n_align, r.pairs)
                                                                : r.pairs);
  std::string why;
  const auto sim = align(options.align, pe.leftCols(n), pg.leftCols(n), &why);
  if (!sim) {
    r.failed = true;
    r.failure_reason = "alignment failed: " + why;
    return r;
  }
  r.alignment = *sim;
  r.scale = sim->scale;
  r.stamps = g.stamps;
  for (Eigen::Index k = 0; k < pg.cols(); ++k) {
    const Eigen::Vector3d p = sim->apply(Eigen::Vector3d(pe.col(k)));
    r.gt_positions.emplace_back(pg.col(k));
    r.est_aligned.push_back(p);
    r.errors.push_back((pg.col(k) - p).norm());
  }
  r.stats = computeStats(r.errors);

  const bool finite = std::all_of(r.errors.begin(), r.errors.end(), [](double x) { return std::isfinite(x); });
  if (r.pairs < options.min_pairs) {
    r.failed = true;
    r.failure_reason = fmt::format("only {} associated poses (at least {} needed)", r.pairs, options.min_pairs);
  } else if (!finite) {
    r.failed = true;
    r.failure_reason = "non-finite position error";
  } else if (r.stats.rmse > options.fail_fraction_of_path * r.gt_length_m) {
    r.failed = true;
    r.failure_reason = fmt::format("ATE RMSE {:.4g} m exceeds {:.3g}% of the ground-truth path length {:.4g} m",
                                   r.stats.rmse, 100.0 * options.fail_fraction_of_path, r.gt_length_m);
  }
  return r;
}

}  // namespace dlvins::eval
