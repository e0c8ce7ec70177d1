#pragma once
/// \file
/// Trajectories built by construction, with known truth: the demo's example and the tests' oracle
/// for alignment and error metrics (until the simulator drives the full pipeline).

#include <cstdint>

#include "dlvins/eval/alignment.h"
#include "dlvins/io/trajectory.h"

namespace dlvins::eval {

/// A smooth figure-eight flight at 1-2 m/s with yaw following the direction of travel and some
/// roll/pitch, sampled at `rate_hz`, with analytic velocities (ASL 17-column states, zero biases).
io::Trajectory makeFigureEight(double duration_s = 60.0, double rate_hz = 200.0, Timestamp t0_ns = 1'000'000'000'000);

struct EstimatePerturbation {
  /// The estimate lives in its own frame: aligning it with this similarity maps it back onto the
  /// ground truth (p_gt ~= s R p_est + t), so alignment must recover exactly this.
  Similarity frame;
  double rate_hz = 20.0;         ///< resampled at this rate (every k-th ground-truth pose)
  double position_noise_m = 0.01;     ///< white noise per pose [m]
  double drift_m_per_sqrt_s = 0.005;  ///< random-walk position drift [m / sqrt(s)]
  double yaw_drift_rad_per_s = 0.0005;
  double time_offset_s = 0.0;    ///< added to the estimate's stamps
  std::uint64_t seed = 42;
};

/// A drifting, noisy estimate of `gt` in another frame (deterministic for a given seed).
io::Trajectory perturbEstimate(const io::Trajectory& gt, const EstimatePerturbation& perturbation);

}  // namespace dlvins::eval
