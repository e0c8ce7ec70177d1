#pragma once
/// \file
/// Monocular structure from motion over the initialization window (after VINS-Mono's
/// initial SfM, written anew): the relative pose of a reference frame l and the newest frame from
/// the 5-point method (essential matrix, RANSAC), triangulation, PnP of the other frames outward
/// from l, more triangulation, then a full bundle adjustment. Up to scale: |t_l_n| = 1 before the
/// adjustment, which keeps frame l's pose and frame n's position fixed.

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/se3.h"

namespace dlvins::init {

/// One feature track over the window: (frame index, normalized image point x/z, y/z).
struct SfmTrack {
  std::uint64_t id = 0;
  std::vector<std::pair<int, Eigen::Vector2d>> observations;  ///< frame indices increasing
};

struct SfmOptions {
  double min_parallax_px = 30.0;      ///< average parallax between l and the newest frame [px]
  int min_correspondences = 20;       ///< tracks shared by l and the newest frame
  double ransac_threshold_px = 0.3;   ///< 5-point RANSAC inlier threshold [px] (VINS-Mono's)
  int min_inliers = 12;
  int min_pnp_points = 10;
  double max_ba_rms_px = 2.0;         ///< the adjustment's RMS reprojection error must stay below [px]
  /// The adjustment stops when the cost changes by less than this fraction (Ceres's default is
  /// 1e-6; the window is re-solved right after, and on the real clip 1e-4 takes 25 -> 19
  /// iterations with the same ATE).
  double ba_function_tolerance = 1e-4;
};

struct SfmResult {
  int reference_frame = 0;               ///< l: T_r_C[l] = identity
  std::vector<SE3> T_r_C;                ///< camera pose per window frame, translation up to scale
  std::map<std::uint64_t, Eigen::Vector3d> points_r;  ///< triangulated tracks, in r
  double rms_px = 0.0;                   ///< after the adjustment
};

/// Relative pose by the 5-point method: T_a_b with |t| = 1 mapping points of camera b into camera a,
/// from normalized points seen in a and b. nullopt when there are too few inliers.
std::optional<SE3> relativePoseFivePoint(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b,
                                         const SfmOptions& options = {}, int* inliers = nullptr);

/// SfM over `num_frames` window frames; the newest is `num_frames - 1`. nullopt when no frame has
/// enough parallax with the newest, a PnP fails, or the adjustment does not fit.
std::optional<SfmResult> solveMonoSfm(const std::vector<SfmTrack>& tracks, int num_frames, const SfmOptions& options = {});

}  // namespace dlvins::init
