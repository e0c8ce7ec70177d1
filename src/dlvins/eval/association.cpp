#include "dlvins/eval/association.h"

#include <algorithm>
#include <cmath>

namespace dlvins::eval {
namespace {

/// For each stamp of `short_s`, the first index of the minimum |long_s[j] + offset - s| if it is
/// <= max_diff. Computed in double with evo's exact operations, using binary search instead of
/// evo's linear scan (same result: shifted stamps are non-decreasing).
void nearest(const io::Trajectory& shorter, const io::Trajectory& longer, double offset, double max_diff,
             std::vector<std::size_t>& ids_short, std::vector<std::size_t>& ids_long) {
  std::vector<double> shifted(longer.size());
  for (std::size_t j = 0; j < longer.size(); ++j) shifted[j] = longer.seconds(j) + offset;
  for (std::size_t i = 0; i < shorter.size(); ++i) {
    const double s = shorter.seconds(i);
    const auto it = std::lower_bound(shifted.begin(), shifted.end(), s);
    std::size_t best = shifted.size();
    double best_diff = INFINITY;
    if (it != shifted.begin()) {
      auto prev = it - 1;
      while (prev != shifted.begin() && *(prev - 1) == *prev) --prev;  // first of equal stamps
      best = static_cast<std::size_t>(prev - shifted.begin());
      best_diff = std::abs(*prev - s);
    }
    if (it != shifted.end() && std::abs(*it - s) < best_diff) {
      best = static_cast<std::size_t>(it - shifted.begin());
      best_diff = std::abs(*it - s);
    }
    if (best < shifted.size() && best_diff <= max_diff) {
      ids_short.push_back(i);
      ids_long.push_back(best);
    }
  }
}

}  // namespace

Association associate(const io::Trajectory& gt, const io::Trajectory& est, const AssociationOptions& options) {
  Association a;
  if (gt.index_stamps || est.index_stamps) {
    const std::size_t n = std::min(gt.size(), est.size());
    for (std::size_t i = 0; i < n; ++i) {
      a.gt_ids.push_back(i);
      a.est_ids.push_back(i);
    }
    return a;
  }
  // evo starts from the trajectory with fewer poses (the estimate when both are equally long).
  if (est.size() > gt.size()) {
    nearest(gt, est, options.offset_s, options.max_diff_s, a.gt_ids, a.est_ids);
  } else {
    nearest(est, gt, -options.offset_s, options.max_diff_s, a.est_ids, a.gt_ids);
  }
  return a;
}

}  // namespace dlvins::eval
