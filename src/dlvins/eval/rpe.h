#pragma once
/// \file
/// Relative pose error with evo's definitions: E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) for reference Q
/// and (aligned) estimate P over index pairs (i, j) picked by a delta in frames, metres (path
/// length) or seconds; translation error |t(E)| [m], rotation error angle(R(E)) [deg].

#include <string_view>
#include <utility>
#include <vector>

#include "dlvins/eval/alignment.h"
#include "dlvins/eval/association.h"
#include "dlvins/eval/stats.h"
#include "dlvins/io/trajectory.h"

namespace dlvins::eval {

enum class DeltaUnit { Frames, Meters, Seconds };

/// "f"/"frames", "m"/"meters", "s"/"seconds"; InputError (field "--delta-unit") otherwise.
DeltaUnit parseDeltaUnit(std::string_view name);
std::string_view deltaUnitName(DeltaUnit unit);

struct RpeOptions {
  double delta = 1.0;
  DeltaUnit unit = DeltaUnit::Frames;
  /// Every pair at distance delta (within delta_tolerance for metres/seconds) instead of
  /// consecutive non-overlapping pairs.
  bool all_pairs = false;
  double delta_tolerance = 0.1;  ///< relative, for all_pairs with metres/seconds (evo's rel_delta_tol)
  /// Pick pairs on the reference rather than the estimate (evo's --pairs_from_reference).
  bool pairs_from_reference = false;
  AlignMode align = AlignMode::None;  ///< evo_rpe aligns only when asked
  AssociationOptions association;
  int n_align = 0;  ///< align on the first n associated poses; <= 0 all
};

struct RpeResult {
  std::size_t poses = 0;  ///< associated poses
  std::vector<std::pair<std::size_t, std::size_t>> id_pairs;
  std::vector<double> translation_errors;  ///< [m]
  std::vector<double> rotation_errors;     ///< [deg]
  ErrorStats translation;
  ErrorStats rotation;
  double scale = 1.0;
};

/// InputError when nothing can be associated or the delta yields no pair (evo raises too).
RpeResult computeRpe(const io::Trajectory& gt, const io::Trajectory& est, const RpeOptions& options = {});

/// Index pairs over a pose list per options (exposed for tests).
std::vector<std::pair<std::size_t, std::size_t>> rpePairs(const io::Trajectory& traj, const RpeOptions& options);

}  // namespace dlvins::eval
