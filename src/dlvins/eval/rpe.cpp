#include "dlvins/eval/rpe.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/eval/ate.h"

namespace dlvins::eval {
namespace {

using Pairs = std::vector<std::pair<std::size_t, std::size_t>>;

Pairs consecutive(const std::vector<std::size_t>& ids) {
  Pairs out;
  for (std::size_t k = 1; k < ids.size(); ++k) out.emplace_back(ids[k - 1], ids[k]);
  return out;
}

Pairs byFrames(std::size_t n, std::size_t delta, bool all_pairs) {
  Pairs out;
  if (all_pairs) {
    for (std::size_t i = 0; i + delta < n; ++i) out.emplace_back(i, i + delta);
    return out;
  }
  std::vector<std::size_t> ids;
  for (std::size_t i = 0; i < n; i += delta) ids.push_back(i);
  return consecutive(ids);
}

Pairs byPath(const io::Trajectory& t, double delta, double tol, bool all_pairs) {
  const std::size_t n = t.size();
  std::vector<double> arc(n, 0.0);  // arc[i]: path length from pose 0 to pose i
  for (std::size_t i = 1; i < n; ++i)
    arc[i] = arc[i - 1] + (t.poses[i].translation() - t.poses[i - 1].translation()).norm();
  if (all_pairs) {
    Pairs out;
    for (std::size_t i = 0; i < n; ++i) {
      // Path length from i is non-decreasing in j: the nearest to delta is next to the crossing.
      const auto it = std::lower_bound(arc.begin() + static_cast<long>(i), arc.end(), arc[i] + delta);
      std::size_t best = n;
      double best_res = INFINITY;
      for (auto c : {it - 1, it}) {
        if (c < arc.begin() + static_cast<long>(i) || c >= arc.end()) continue;
        const double len = *c - arc[i];
        const double res = std::abs(len - delta);
        if (len >= delta - tol && len <= delta + tol && res < best_res) {
          best_res = res;
          best = static_cast<std::size_t>(c - arc.begin());
        }
      }
      if (best < n && best > i) out.emplace_back(i, best);
    }
    return out;
  }
  // evo's consecutive rule: the first id is where the accumulated path first reaches delta.
  std::vector<std::size_t> ids;
  double current = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) current += (t.poses[i].translation() - t.poses[i - 1].translation()).norm();
    if (current >= delta) {
      ids.push_back(i);
      current = 0.0;
    }
  }
  return consecutive(ids);
}

Pairs bySeconds(const io::Trajectory& t, double delta, double tol, bool all_pairs) {
  const std::size_t n = t.size();
  const auto first_after = [&](std::size_t i) {
    std::size_t j = i + 1;
    while (j < n && t.seconds(j) - t.seconds(i) < delta) ++j;
    return j;
  };
  Pairs out;
  if (all_pairs) {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t j = first_after(i);
      if (j < n && t.seconds(j) - t.seconds(i) <= delta + tol) out.emplace_back(i, j);
    }
    return out;
  }
  std::vector<std::size_t> ids;
  for (std::size_t i = 0; i < n; i = first_after(i)) ids.push_back(i);
  return consecutive(ids);
}

}  // namespace

DeltaUnit parseDeltaUnit(std::string_view name) {
  if (name == "f" || name == "frames") return DeltaUnit::Frames;
  if (name == "m" || name == "meters" || name == "metres") return DeltaUnit::Meters;
  if (name == "s" || name == "seconds") return DeltaUnit::Seconds;
  throw InputError(fmt::format("unknown delta unit '{}' (known: f|frames, m|meters, s|seconds)", name),
                   {"", 0, "--delta-unit"});
}

std::string_view deltaUnitName(DeltaUnit unit) {
  switch (unit) {
    case DeltaUnit::Frames: return "frames";
    case DeltaUnit::Meters: return "meters";
    case DeltaUnit::Seconds: return "seconds";
  }
  return "?";
}

Pairs rpePairs(const io::Trajectory& traj, const RpeOptions& o) {
  if (!(o.delta > 0.0) || !std::isfinite(o.delta)) throw InputError("must be a positive number", {"", 0, "--delta"});
  switch (o.unit) {
    case DeltaUnit::Frames:
      if (o.delta != std::floor(o.delta))
        throw InputError("must be an integer for delta unit frames", {"", 0, "--delta"});
      return byFrames(traj.size(), static_cast<std::size_t>(o.delta), o.all_pairs);
    case DeltaUnit::Meters: return byPath(traj, o.delta, o.delta * o.delta_tolerance, o.all_pairs);
    case DeltaUnit::Seconds: return bySeconds(traj, o.delta, o.delta * o.delta_tolerance, o.all_pairs);
  }
  return {};
}

RpeResult computeRpe(const io::Trajectory& gt, const io::Trajectory& est, const RpeOptions& options) {
  const Association a = associate(gt, est, options.association);
  if (a.size() == 0)
    throw InputError(fmt::format("no matching timestamps with {} (max diff {} s, offset {} s)", gt.source,
                                 options.association.max_diff_s, options.association.offset_s),
                     {est.source, 0, "timestamp"});
  const io::Trajectory g = gt.subset(a.gt_ids);
  io::Trajectory e = est.subset(a.est_ids);
  RpeResult r;
  r.poses = a.size();
  if (options.align != AlignMode::None) {
    const auto n = static_cast<Eigen::Index>(
        options.n_align > 0 ? std::min<std::size_t>(options.n_align, r.poses) : r.poses);
    std::string why;
    const auto sim = align(options.align, e.positions().leftCols(n), g.positions().leftCols(n), &why);
    if (!sim) throw InputError("alignment failed: " + why, {est.source, 0, ""});
    e = applyAlignment(e, *sim);
    r.scale = sim->scale;
  }
  r.id_pairs = rpePairs(options.pairs_from_reference ? g : e, options);
  if (r.id_pairs.empty())
    throw InputError(fmt::format("delta {} {} gives no pose pairs among {} poses; try a smaller delta", options.delta,
                                 deltaUnitName(options.unit), r.poses),
                     {"", 0, "--delta"});
  // On 4x4 matrices like evo (inverse by transpose), so raw KITTI rotations give evo's numbers.
  const auto relative = [](const Eigen::Matrix4d& from, const Eigen::Matrix4d& to) {
    Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
    inv.topLeftCorner<3, 3>() = from.topLeftCorner<3, 3>().transpose();
    inv.topRightCorner<3, 1>() = -(from.topLeftCorner<3, 3>().transpose() * from.topRightCorner<3, 1>());
    return Eigen::Matrix4d(inv * to);
  };
  for (const auto& [i, j] : r.id_pairs) {
    const Eigen::Matrix4d err = relative(relative(g.matrix(i), g.matrix(j)), relative(e.matrix(i), e.matrix(j)));
    r.translation_errors.push_back(err.topRightCorner<3, 1>().norm());
    r.rotation_errors.push_back(so3::log(so3::orthonormalize(err.topLeftCorner<3, 3>())).norm() * 180.0 /
                                std::numbers::pi);
  }
  r.translation = computeStats(r.translation_errors);
  r.rotation = computeStats(r.rotation_errors);
  return r;
}

}  // namespace dlvins::eval
