#pragma once
/// \file
/// The 4-DoF pose graph of the loop closer. One node per keyframe holds its corrected position and
/// yaw (x, y, z, yaw); roll and pitch are observable from gravity and stay those of the odometry.
/// Sequential edges join each keyframe to its predecessors in its segment with the odometry's
/// relative pose; loop edges carry verified relative poses (PnP). The residual is FourDofFactor
/// (four_dof_factor.h); the solver is Ceres (sparse normal Cholesky), kept out of this header.
///
/// Robustness against false loops, in two layers:
///  1. An odometry gate when a loop is added: within one segment the odometry's relative pose
///     between the two keyframes is wrong only by the drift over the path travelled between them,
///     so a loop that disagrees with it by more than gate_floor_m + gate_drift_m_per_m * path (or in
///     yaw by gate_floor_rad + gate_drift_rad_per_m * path) is rejected outright; any loop whose
///     gravity direction disagrees with the odometry's by more than gate_tilt_rad is too (roll and
///     pitch are observable, even across segments). This catches the typical false loop (a look-alike
///     place metres away) even when it is the only loop, where no solve can tell it from drift.
///  2. A consistency check in every optimize(): the nodes start from the least-squares solution
///     with every loop on a plain quadratic cost (closed form, four_dof_init.h: a large true
///     correction pulls the graph all the way, where a redescending loss from the odometry's guess
///     would ignore it), the graph is solved with a Cauchy loss on each loop's whitened residual (a
///     loop the others contradict stops pulling), and while the worst loop's whitened squared
///     residual exceeds loop_chi2_gate it is switched off and the rest re-solved from a new start.
///     Each switch-off costs one more solve; all loops are re-examined in every optimize() (a loop
///     rejected once may fit once other loops exist).
/// Why not pairwise consistency (PCM) or switchable constraints: PCM needs the same drift model as
/// the gate for its cycles plus a maximum clique, and switch variables need priors tuned per data
/// set; the gate and the post-solve chi-square test use quantities with a plain meaning (metres
/// of drift per metre travelled, a chi-square quantile) and cost nothing when every loop is true.
/// A false loop that passes the gate while no true loop contradicts it is accepted: with only
/// odometry to compare against it cannot be told from drift.
///
/// Segments: an estimator reset starts a new segment (no sequential edge across it). The oldest
/// keyframe of the oldest segment is the fixed gauge; a segment joined to an older one by an active
/// loop (directly or through other segments) is first moved rigidly (4 DoF) onto it through that
/// loop and then optimized with it; a segment not joined keeps its first node fixed where it was
/// added (and returns there when the loop that joined it is rejected later).
///
/// Nodes are warm-started: they keep their values between optimize() calls, and a new keyframe
/// starts at drift() * T_odom_B. Not thread-safe: the loop closer owns it on its own thread.

#include <cstddef>
#include <cstdint>
#include <memory>

#include "dlvins/core/se3.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::loop {

/// Keys `loop.pose_graph.*`.
struct PoseGraphOptions {
  int sequential_edges = 4;  ///< edges from each keyframe to its N predecessors in its segment
  /// Sequential edges follow the odometry's drift: a translation sigma of
  /// sqrt(sequential_sigma_m^2 + (sequential_sigma_m_per_m * d)^2), d the path travelled between the
  /// two keyframes (odometry), and likewise in yaw (with a term in the angle turned as well). A VIO
  /// drifts with distance, not per keyframe: a fixed sigma per edge lets loops bend good odometry
  /// wherever the keyframes are dense. The N overlapping edges of a keyframe are treated as
  /// independent; with sigmas proportional to their spans that stiffens the chain by
  /// 1 + 1/2 + ... + 1/N in information (2.1 for N = 4) over a single chain of edges. The defaults are
  /// set from the simulated EuRoC flight's odometry (3 mm per 0.5 m, 14 mm per 8 m) with room to spare.
  double sequential_sigma_m = 0.002;        ///< translation sigma of a sequential edge, floor [m]
  double sequential_sigma_m_per_m = 0.02;   ///< translation sigma per metre travelled [m/m]
  double sequential_sigma_yaw_rad = 0.0005; ///< yaw sigma of a sequential edge, floor [rad]
  double sequential_sigma_yaw_rad_per_m = 0.002;  ///< yaw sigma per metre travelled [rad/m]
  /// Yaw sigma per radian turned [rad/rad]: a gyro's scale and axis errors turn into heading error
  /// as the body rotates, whatever the distance (a hovering turn drifts too).
  double sequential_sigma_yaw_rad_per_rad = 0.01;
  /// Sigmas of a loop edge that comes without a covariance of its own (addLoop without one).
  double loop_sigma_m = 0.05;              ///< translation sigma of a loop edge (PnP) [m]
  double loop_sigma_yaw_rad = 0.01;        ///< yaw sigma of a loop edge [rad]
  /// A loop with its own covariance (the PnP's, loop/verification.h) gets this much more, added in
  /// quadrature: what the PnP model leaves out (calibration, the landmarks' correlated errors).
  double loop_floor_m = 0.005;             ///< [m]
  double loop_floor_yaw_rad = 0.001;       ///< [rad]
  double loop_loss_scale = 3.0;
  /// A loop whose whitened squared residual (4 DoF) exceeds this after the robust solve is switched
  /// off; 18.47 is the 99.9 % quantile of chi-square with 4 degrees of freedom.
  double loop_chi2_gate = 18.47;
  double gate_floor_m = 0.5;  ///< odometry gate: translation disagreement always tolerated [m]
  /// Odometry gate: translation disagreement tolerated per metre travelled between the two
  /// keyframes [m/m] (VIO drifts 0.5-2 %; 10 % is generous).
  double gate_drift_m_per_m = 0.1;
  double gate_floor_rad = 0.2;         ///< odometry gate: yaw disagreement always tolerated [rad]
  double gate_drift_rad_per_m = 0.01;  ///< odometry gate: yaw disagreement per metre travelled [rad/m]
  double gate_tilt_rad = 0.1;          ///< largest disagreement of the gravity direction [rad]
  int max_iterations = 50;             ///< Levenberg-Marquardt iterations per Ceres solve
  /// A solve stops when a step lowers the cost by less than this fraction of it. From the closed-form
  /// start the first step does nearly all the work: 1e-4 stops after two steps where Ceres's 1e-6
  /// takes five or six, for positions within 3 mm of it on the tests' drifting two-lap circle.
  double function_tolerance = 1e-4;
};
void describeOptions(config::OptionScope& scope, PoseGraphOptions& options);

struct PoseGraphSummary {
  int loops_active = 0;    ///< loop edges in the final solve
  int loops_rejected = 0;  ///< loop edges switched off (odometry gate or chi-square test)
  int iterations = 0;      ///< Levenberg-Marquardt iterations over all solves
  double solve_ms = 0;     ///< wall time of optimize() [ms]
  bool converged = false;  ///< the final solve converged (true when no loop needed a solve)
  int solves = 0;          ///< Ceres solves: 0 without loops, else 1 + one per loop switched off
};

/// Why a loop is (not) in the graph.
enum class LoopState {
  Active,        ///< in the last solve (or not yet examined: added after the last optimize)
  OdometryGate,  ///< disagrees with the odometry by more than drift can explain (set when added)
  Inconsistent,  ///< its residual failed the chi-square test in the last optimize
};
/// "active", "odometry_gate", "inconsistent".
const char* toString(LoopState state);

class PoseGraph {
 public:
  /// Validates `options` (InputError naming the key `loop.pose_graph.*`).
  explicit PoseGraph(PoseGraphOptions options = {});
  ~PoseGraph();
  PoseGraph(PoseGraph&&) noexcept;
  PoseGraph& operator=(PoseGraph&&) noexcept;

  /// Adds keyframe `id` (strictly increasing ids) with its odometry pose T_odom_B (the node starts at
  /// drift() * T_odom_B). `new_segment`: the odometry restarted (estimator reset): no sequential edge
  /// to the previous keyframe; the new segment keeps its own gauge until a loop edge joins it to an
  /// older one. InputError for a non-increasing id or a non-finite pose.
  void addKeyframe(std::uint64_t id, const SE3& T_odom_B, bool new_segment = false);
  /// A loop edge: T_match_query, the measured pose of keyframe `query` in keyframe `match`'s body frame
  /// (from PnP); both ids must exist and differ (InputError otherwise). Returns the loop's index
  /// (0, 1, ... in order of addition). The odometry gate runs here; the loop enters the graph at the
  /// next optimize().
  /// `covariance` (optional): of T_match_query's right perturbation [rho (m), phi (rad)] in the query
  /// body frame, T_match_query * Exp(delta) (6x6); without it the loop gets loop_sigma_m and
  /// loop_sigma_yaw_rad.
  std::size_t addLoop(std::uint64_t match, std::uint64_t query, const SE3& T_match_query,
                      const Eigen::Matrix<double, 6, 6>* covariance = nullptr);
  /// The 4x4 covariance of loop `loop`'s 4-DoF measurement [t (m, match body frame); yaw (rad)].
  Eigen::Matrix4d loopCovariance(std::size_t loop) const;
  /// Optimizes all nodes (the oldest keyframe of the oldest segment is the fixed gauge; a segment not yet
  /// joined by any loop keeps its first node fixed).
  PoseGraphSummary optimize();
  SE3 pose(std::uint64_t id) const;         ///< corrected T_W_B of a keyframe (InputError if unknown)
  bool loopActive(std::size_t loop) const;  ///< false when the consistency check rejected it
  LoopState loopState(std::size_t loop) const;
  /// T_W_odom: the 4-DoF (yaw + translation) correction that maps the newest keyframe's odometry pose onto its
  /// corrected pose (identity before any loop); apply to odometry poses published after it.
  SE3 drift() const;
  std::size_t size() const;   ///< keyframes
  std::size_t loops() const;  ///< loop edges added (active or not)
  const PoseGraphOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dlvins::loop
