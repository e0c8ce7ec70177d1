#include "dlvins/loop/pose_graph/pose_graph.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"
#include "dlvins/loop/pose_graph/four_dof_factor.h"
#include "dlvins/loop/pose_graph/four_dof_init.h"

namespace dlvins::loop {

void describeOptions(config::OptionScope& s, PoseGraphOptions& o) {
  s.add("sequential_edges", o.sequential_edges, "edges from each keyframe to its N predecessors in its segment")
      .atLeast(1);
  s.add("sequential_sigma_m", o.sequential_sigma_m, "translation sigma of a sequential edge, floor [m]")
      .greaterThan(0.0);
  s.add("sequential_sigma_m_per_m", o.sequential_sigma_m_per_m,
        "translation sigma of a sequential edge per metre travelled between its keyframes [m/m]")
      .atLeast(0.0);
  s.add("sequential_sigma_yaw_rad", o.sequential_sigma_yaw_rad, "yaw sigma of a sequential edge, floor [rad]")
      .greaterThan(0.0);
  s.add("sequential_sigma_yaw_rad_per_m", o.sequential_sigma_yaw_rad_per_m,
        "yaw sigma of a sequential edge per metre travelled between its keyframes [rad/m]")
      .atLeast(0.0);
  s.add("sequential_sigma_yaw_rad_per_rad", o.sequential_sigma_yaw_rad_per_rad,
        "yaw sigma of a sequential edge per radian turned between its keyframes [rad/rad]")
      .atLeast(0.0);
  s.add("loop_sigma_m", o.loop_sigma_m, "translation sigma of a loop edge without a covariance [m]").greaterThan(0.0);
  s.add("loop_sigma_yaw_rad", o.loop_sigma_yaw_rad, "yaw sigma of a loop edge without a covariance [rad]")
      .greaterThan(0.0);
  s.add("loop_floor_m", o.loop_floor_m, "added in quadrature to a loop covariance's translation sigma [m]")
      .atLeast(0.0);
  s.add("loop_floor_yaw_rad", o.loop_floor_yaw_rad, "added in quadrature to a loop covariance's yaw sigma [rad]")
      .atLeast(0.0);
  s.add("loop_loss_scale", o.loop_loss_scale, "Cauchy loss scale on a loop's whitened residual norm [sigmas]")
      .greaterThan(0.0);
  s.add("loop_chi2_gate", o.loop_chi2_gate,
        "a loop whose whitened squared residual (4 DoF) exceeds this after the robust solve is switched off")
      .greaterThan(0.0);
  s.add("gate_floor_m", o.gate_floor_m, "odometry gate: translation disagreement always tolerated [m]").atLeast(0.0);
  s.add("gate_drift_m_per_m", o.gate_drift_m_per_m,
        "odometry gate: translation disagreement tolerated per metre travelled between the keyframes [m/m]")
      .atLeast(0.0);
  s.add("gate_floor_rad", o.gate_floor_rad, "odometry gate: yaw disagreement always tolerated [rad]").atLeast(0.0);
  s.add("gate_drift_rad_per_m", o.gate_drift_rad_per_m,
        "odometry gate: yaw disagreement tolerated per metre travelled [rad/m]")
      .atLeast(0.0);
  s.add("gate_tilt_rad", o.gate_tilt_rad, "largest disagreement of a loop's gravity direction with the odometry [rad]")
      .greaterThan(0.0);
  s.add("max_iterations", o.max_iterations, "Levenberg-Marquardt iterations per Ceres solve").atLeast(1);
  s.add("function_tolerance", o.function_tolerance,
        "a solve stops when a step lowers the cost by less than this fraction of it")
      .greaterThan(0.0)
      .atMost(1.0);
}

const char* toString(LoopState state) {
  switch (state) {
    case LoopState::Active:
      return "active";
    case LoopState::OdometryGate:
      return "odometry_gate";
    case LoopState::Inconsistent:
      return "inconsistent";
  }
  return "?";
}

namespace {

bool finite(const SE3& T) { return T.translation().allFinite() && T.quaternion().coeffs().allFinite(); }

}  // namespace

struct PoseGraph::Impl {
  struct Node {
    std::uint64_t id = 0;
    std::array<double, 4> x{};  ///< [x, y, z, yaw] of the corrected pose (world; m, rad)
    Eigen::Matrix3d R_tilt;     ///< roll-pitch from the odometry: R_odom_B = Rz(yaw_odom) R_tilt
    SE3 T_odom_B;
    double yaw_odom = 0.0;
    std::size_t segment = 0;
    double path_m = 0.0;  ///< distance travelled since the segment's first keyframe (odometry) [m]
    double turn_rad = 0.0;  ///< rotation angle turned since the segment's first keyframe (odometry) [rad]
    bool constant = false;
  };
  struct Segment {
    std::size_t first = 0;           ///< node index of its first keyframe
    std::size_t end = 0;             ///< one past its last node
    std::array<double, 4> origin{};  ///< its first node where it was added (its own gauge)
    /// The root segment it was moved onto in the last optimize (-1: its own gauge).
    long placed_root = -1;
  };
  struct Edge {
    std::size_t i = 0, j = 0;  ///< node indices
    FourDofMeasurement z;
    double w_t = 1.0, w_yaw = 1.0;  ///< 1 / sigma
  };
  struct Loop {
    std::size_t match = 0, query = 0;  ///< node indices
    SE3 T_match_query;
    FourDofMeasurement z;
    Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();  ///< of [t; yaw]
    double w_t = 1.0, w_yaw = 1.0;  ///< isotropic 1 / sigma for the closed-form start
    std::unique_ptr<FourDofFactor> cost;
    ceres::ResidualBlockId block = nullptr;  ///< in the problem (null: not in the graph)
    LoopState state = LoopState::Active;
  };

  explicit Impl(const PoseGraphOptions& o) : options(o), cauchy(o.loop_loss_scale), problem(problemOptions()) {}

  static ceres::Problem::Options problemOptions() {
    ceres::Problem::Options p;
    p.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    p.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    p.enable_fast_removal = true;  // loop edges leave and re-enter the problem
    return p;
  }

  std::size_t index(std::uint64_t id, const char* field) const {
    const auto it =
        std::lower_bound(nodes.begin(), nodes.end(), id, [](const Node& n, std::uint64_t v) { return n.id < v; });
    if (it == nodes.end() || it->id != id)
      throw InputError("pose graph: no keyframe with id " + std::to_string(id), {"", 0, field});
    return static_cast<std::size_t>(it - nodes.begin());
  }

  SE3 poseOf(const Node& n) const {
    return SE3(Eigen::Matrix3d(rotationZ(n.x[3]) * n.R_tilt), Eigen::Vector3d(n.x[0], n.x[1], n.x[2]));
  }

  void setConstant(Node& n, bool constant) {
    if (n.constant == constant) return;
    if (constant)
      problem.SetParameterBlockConstant(n.x.data());
    else
      problem.SetParameterBlockVariable(n.x.data());
    n.constant = constant;
  }

  /// Applies the 4-DoF transform (yaw g, then translation t) to every node of segment `s`.
  void moveSegment(const Segment& s, double g, const Eigen::Vector3d& t) {
    const Eigen::Matrix3d R = rotationZ(g);
    for (std::size_t k = s.first; k < s.end; ++k) {
      auto& x = nodes[k].x;
      const Eigen::Vector3d p = R * Eigen::Vector3d(x[0], x[1], x[2]) + t;
      x = {p.x(), p.y(), p.z(), wrapAngle(x[3] + g)};
    }
  }

  /// Moves segment `s` rigidly so that `node` lands at 4-DoF pose (p, yaw).
  void moveSegmentTo(const Segment& s, const Node& node, const Eigen::Vector3d& p, double yaw) {
    const double g = yaw - node.x[3];
    moveSegment(s, g, p - rotationZ(g) * Eigen::Vector3d(node.x[0], node.x[1], node.x[2]));
  }

  /// Gauges: the oldest segment of each group joined by active loops is the group's root and keeps
  /// its first node fixed at its origin; the others are moved onto the root through the loop that
  /// first reaches them (unless already placed under that root) and float.
  void placeSegments() {
    const std::size_t n = segments.size();
    std::vector<long> root(n, -1);
    std::vector<std::size_t> queue;
    for (std::size_t s = 0; s < n; ++s) {
      if (root[s] >= 0) continue;
      root[s] = static_cast<long>(s);
      Segment& seg = segments[s];
      if (seg.placed_root >= 0) {  // it was joined, and no longer is: back to its own gauge
        moveSegmentTo(seg, nodes[seg.first], {seg.origin[0], seg.origin[1], seg.origin[2]}, seg.origin[3]);
        seg.placed_root = -1;
      }
      setConstant(nodes[seg.first], true);
      queue.assign(1, s);
      for (std::size_t head = 0; head < queue.size(); ++head) {
        const std::size_t a = queue[head];
        for (const Loop& l : loops) {
          if (!l.block) continue;
          const std::size_t sm = nodes[l.match].segment, sq = nodes[l.query].segment;
          if (sm == sq || (sm != a && sq != a)) continue;
          const std::size_t b = sm == a ? sq : sm;
          if (root[b] >= 0) continue;
          root[b] = static_cast<long>(s);
          Segment& other = segments[b];
          if (other.placed_root != static_cast<long>(s)) {
            // The loop exact: the node in b goes where the node in a and the measurement put it.
            const bool query_in_b = sq == b;
            const Node& anchor = nodes[query_in_b ? l.match : l.query];
            const Node& moved = nodes[query_in_b ? l.query : l.match];
            const SE3 T = poseOf(anchor) * (query_in_b ? l.T_match_query : l.T_match_query.inverse());
            moveSegmentTo(other, moved, T.translation(), yawOf(T.rotation()));
            other.placed_root = static_cast<long>(s);
          }
          setConstant(nodes[other.first], false);
          queue.push_back(b);
        }
      }
    }
  }

  void solve(PoseGraphSummary& summary) {
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    o.max_num_iterations = options.max_iterations;
    o.function_tolerance = options.function_tolerance;
    o.num_threads = 1;  // the loop thread shares the machine with the odometry
    o.logging_type = ceres::SILENT;
    ceres::Solver::Summary s;
    ceres::Solve(o, &problem, &s);
    summary.iterations += s.num_successful_steps + s.num_unsuccessful_steps;
    summary.converged = s.termination_type == ceres::CONVERGENCE;
    ++summary.solves;
  }

  /// The decoupled closed-form solution over the sequential edges and the loops in the problem.
  void initialize() {
    init_nodes.resize(nodes.size());
    for (std::size_t k = 0; k < nodes.size(); ++k) init_nodes[k] = {&nodes[k].x, &nodes[k].R_tilt, nodes[k].constant};
    init_edges.clear();
    for (const Edge& e : edges) init_edges.push_back({e.i, e.j, &e.z, e.w_t, e.w_yaw});
    for (const Loop& l : loops)
      if (l.block) init_edges.push_back({l.match, l.query, &l.z, l.w_t, l.w_yaw});
    initializer.run(init_nodes, init_edges);  // on failure the solve starts from where the nodes are
  }

  double chi2(const Loop& l) const {
    const double* params[] = {nodes[l.match].x.data(), nodes[l.query].x.data()};
    Eigen::Vector4d r;
    l.cost->Evaluate(params, r.data(), nullptr);
    return r.squaredNorm();
  }

  PoseGraphOptions options;
  std::deque<Node> nodes;  // a deque: Ceres holds pointers to the parameter blocks
  std::vector<Segment> segments;
  std::deque<Loop> loops;
  std::vector<Edge> edges;  ///< sequential edges, in the order of `sequential`
  std::vector<std::unique_ptr<FourDofFactor>> sequential;
  ceres::CauchyLoss cauchy;
  FourDofInitializer initializer;
  std::vector<InitNode> init_nodes;
  std::vector<InitEdge> init_edges;
  ceres::Problem problem;  // last: destroyed before the costs it points to
};

PoseGraph::PoseGraph(PoseGraphOptions options) {
  config::validateOptions("loop.pose_graph", options);
  impl_ = std::make_unique<Impl>(options);
}
PoseGraph::~PoseGraph() = default;
PoseGraph::PoseGraph(PoseGraph&&) noexcept = default;
PoseGraph& PoseGraph::operator=(PoseGraph&&) noexcept = default;

const PoseGraphOptions& PoseGraph::options() const { return impl_->options; }
std::size_t PoseGraph::size() const { return impl_->nodes.size(); }
std::size_t PoseGraph::loops() const { return impl_->loops.size(); }

void PoseGraph::addKeyframe(std::uint64_t id, const SE3& T_odom_B, bool new_segment) {
  Impl& g = *impl_;
  if (!g.nodes.empty() && id <= g.nodes.back().id)
    throw InputError("pose graph: keyframe id " + std::to_string(id) + " is not greater than the previous id " +
                         std::to_string(g.nodes.back().id),
                     {"", 0, "id"});
  if (!finite(T_odom_B))
    throw InputError("pose graph: keyframe " + std::to_string(id) + " has a non-finite pose", {"", 0, "T_odom_B"});
  const SE3 T_W_B = drift() * T_odom_B;
  const Eigen::Matrix3d R_odom = T_odom_B.rotation();
  Impl::Node node;
  node.id = id;
  node.T_odom_B = T_odom_B;
  node.yaw_odom = yawOf(R_odom);
  node.R_tilt = rotationZ(-node.yaw_odom) * R_odom;
  node.x = {T_W_B.translation().x(), T_W_B.translation().y(), T_W_B.translation().z(), yawOf(T_W_B.rotation())};
  const bool first = g.nodes.empty() || new_segment;
  if (!first) {
    const Impl::Node& prev = g.nodes.back();
    node.segment = prev.segment;
    node.path_m = prev.path_m + (T_odom_B.translation() - prev.T_odom_B.translation()).norm();
    node.turn_rad = prev.turn_rad + prev.T_odom_B.quaternion().angularDistance(T_odom_B.quaternion());
  } else {
    node.segment = g.segments.size();
  }
  g.nodes.push_back(node);
  Impl::Node& added = g.nodes.back();
  const std::size_t idx = g.nodes.size() - 1;
  if (first) {
    Impl::Segment seg;
    seg.first = idx;
    seg.origin = added.x;
    g.segments.push_back(seg);
    g.problem.AddParameterBlock(added.x.data(), 4);
    g.setConstant(added, true);
  }
  Impl::Segment& seg = g.segments[added.segment];
  seg.end = idx + 1;
  for (int k = 1; k <= g.options.sequential_edges; ++k) {
    if (idx < seg.first + static_cast<std::size_t>(k)) break;
    Impl::Node& before = g.nodes[idx - static_cast<std::size_t>(k)];
    const FourDofMeasurement z =
        fourDofMeasurement(before.T_odom_B.rotation(), before.T_odom_B.inverse() * added.T_odom_B);
    // Drift grows with the distance travelled between the two keyframes.
    const PoseGraphOptions& o = g.options;
    const double d = added.path_m - before.path_m, turn = added.turn_rad - before.turn_rad;
    const double sigma_t = std::hypot(o.sequential_sigma_m, o.sequential_sigma_m_per_m * d);
    const double sigma_yaw = std::hypot(o.sequential_sigma_yaw_rad, o.sequential_sigma_yaw_rad_per_m * d,
                                        o.sequential_sigma_yaw_rad_per_rad * turn);
    g.edges.push_back({idx - static_cast<std::size_t>(k), idx, z, 1.0 / sigma_t, 1.0 / sigma_yaw});
    g.sequential.push_back(std::make_unique<FourDofFactor>(z, before.R_tilt, sigma_t, sigma_yaw));
    g.problem.AddResidualBlock(g.sequential.back().get(), nullptr, before.x.data(), added.x.data());
  }
}

std::size_t PoseGraph::addLoop(std::uint64_t match, std::uint64_t query, const SE3& T_match_query,
                               const Eigen::Matrix<double, 6, 6>* covariance) {
  Impl& g = *impl_;
  const std::size_t m = g.index(match, "match");
  const std::size_t q = g.index(query, "query");
  if (m == q)
    throw InputError("pose graph: a loop needs two keyframes, got " + std::to_string(match) + " twice",
                     {"", 0, "query"});
  if (!finite(T_match_query))
    throw InputError(
        "pose graph: loop " + std::to_string(match) + "-" + std::to_string(query) + " has a non-finite pose",
        {"", 0, "T_match_query"});
  const Impl::Node& nm = g.nodes[m];
  const Impl::Node& nq = g.nodes[q];
  const PoseGraphOptions& o = g.options;

  // Odometry gate. Gravity first: the query's attitude through the loop against its odometry attitude
  // (both odometry frames are gravity aligned, also across segments).
  const Eigen::Matrix3d R_q_loop = nm.T_odom_B.rotation() * T_match_query.rotation();
  const Eigen::Matrix3d R_q_odom = nq.T_odom_B.rotation();
  const Eigen::Vector3d z_loop = R_q_loop.row(2).transpose(), z_odom = R_q_odom.row(2).transpose();
  bool plausible = std::atan2(z_loop.cross(z_odom).norm(), z_loop.dot(z_odom)) <= o.gate_tilt_rad;
  if (nm.segment == nq.segment) {
    const double path = std::abs(nq.path_m - nm.path_m);
    const SE3 T_pred = nm.T_odom_B.inverse() * nq.T_odom_B;
    const double dt = (T_match_query.translation() - T_pred.translation()).norm();
    const double dyaw = std::abs(wrapAngle(yawOf(R_q_loop) - nq.yaw_odom));
    plausible = plausible && dt <= o.gate_floor_m + o.gate_drift_m_per_m * path &&
                dyaw <= o.gate_floor_rad + o.gate_drift_rad_per_m * path;
  }

  Impl::Loop& l = g.loops.emplace_back();
  l.match = m;
  l.query = q;
  l.T_match_query = T_match_query;
  l.z = fourDofMeasurement(nm.T_odom_B.rotation(), T_match_query);
  if (covariance && covariance->allFinite()) {
    // The 4-DoF measurement's covariance from the 6-DoF one: t = t0 + R_mq rho, and the yaw's
    // derivative in phi by central differences (the twist about world z of R_W_m R_mq Exp(phi)).
    Eigen::Matrix<double, 4, 6> J = Eigen::Matrix<double, 4, 6>::Zero();
    const Eigen::Matrix3d R_mq = T_match_query.rotation();
    J.block<3, 3>(0, 0) = R_mq;
    const Eigen::Matrix3d R_W_q = nm.T_odom_B.rotation() * R_mq;
    constexpr double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Matrix3d Rp = R_W_q * Eigen::AngleAxisd(h, Eigen::Vector3d::Unit(k)).toRotationMatrix();
      const Eigen::Matrix3d Rm = R_W_q * Eigen::AngleAxisd(-h, Eigen::Vector3d::Unit(k)).toRotationMatrix();
      J(3, 3 + k) = wrapAngle(yawOf(Rp) - yawOf(Rm)) / (2.0 * h);
    }
    l.covariance = J * (*covariance) * J.transpose();
    l.covariance.diagonal() += Eigen::Vector4d(o.loop_floor_m * o.loop_floor_m, o.loop_floor_m * o.loop_floor_m,
                                               o.loop_floor_m * o.loop_floor_m,
                                               o.loop_floor_yaw_rad * o.loop_floor_yaw_rad);
    l.covariance = 0.5 * (l.covariance + l.covariance.transpose());
  } else {
    l.covariance = Eigen::Vector4d(o.loop_sigma_m * o.loop_sigma_m, o.loop_sigma_m * o.loop_sigma_m,
                                   o.loop_sigma_m * o.loop_sigma_m, o.loop_sigma_yaw_rad * o.loop_sigma_yaw_rad)
                       .asDiagonal();
  }
  l.w_t = 1.0 / std::sqrt(std::max(l.covariance.topLeftCorner<3, 3>().trace() / 3.0, 1e-18));
  l.w_yaw = 1.0 / std::sqrt(std::max(l.covariance(3, 3), 1e-18));
  l.cost = std::make_unique<FourDofFactor>(l.z, nm.R_tilt, sqrtInformationOf(l.covariance));
  l.state = plausible ? LoopState::Active : LoopState::OdometryGate;
  return g.loops.size() - 1;
}

PoseGraphSummary PoseGraph::optimize() {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& g = *impl_;
  PoseGraphSummary summary;
  // Every loop that passed the gate is (re-)examined.
  int active = 0;
  for (Impl::Loop& l : g.loops) {
    if (l.state == LoopState::OdometryGate) continue;
    l.state = LoopState::Active;
    if (!l.block)
      l.block =
          g.problem.AddResidualBlock(l.cost.get(), &g.cauchy, g.nodes[l.match].x.data(), g.nodes[l.query].x.data());
    ++active;
  }
  if (active == 0) {
    // No loop ever entered the graph: every node still is drift() * T_odom_B of its segment, which
    // satisfies every sequential edge exactly.
    summary.converged = true;
  } else {
    // The least-squares start (a loop far from the odometry's guess is a large true correction
    // as often as a false loop: the Cauchy solve from the odometry would ignore both), the robust
    // solve, then the worst loop switched off and the rest re-solved while one fails the test.
    g.placeSegments();
    g.initialize();
    g.solve(summary);
    while (true) {
      Impl::Loop* worst = nullptr;
      double worst_chi2 = g.options.loop_chi2_gate;
      for (Impl::Loop& l : g.loops) {
        if (!l.block) continue;
        const double c = g.chi2(l);
        if (c > worst_chi2) {
          worst_chi2 = c;
          worst = &l;
        }
      }
      if (!worst) break;
      g.problem.RemoveResidualBlock(worst->block);
      worst->block = nullptr;
      worst->state = LoopState::Inconsistent;
      --active;
      g.placeSegments();
      g.initialize();
      g.solve(summary);
    }
    for (Impl::Node& n : g.nodes) n.x[3] = wrapAngle(n.x[3]);
  }
  summary.loops_active = active;
  summary.loops_rejected = static_cast<int>(g.loops.size()) - active;
  summary.solve_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

SE3 PoseGraph::pose(std::uint64_t id) const { return impl_->poseOf(impl_->nodes[impl_->index(id, "id")]); }

LoopState PoseGraph::loopState(std::size_t loop) const {
  if (loop >= impl_->loops.size())
    throw InputError(
        "pose graph: no loop " + std::to_string(loop) + " (" + std::to_string(impl_->loops.size()) + " added)",
        {"", 0, "loop"});
  return impl_->loops[loop].state;
}

Eigen::Matrix4d PoseGraph::loopCovariance(std::size_t loop) const {
  loopState(loop);  // the range check
  return impl_->loops[loop].covariance;
}

bool PoseGraph::loopActive(std::size_t loop) const { return loopState(loop) == LoopState::Active; }

SE3 PoseGraph::drift() const {
  if (impl_->nodes.empty()) return SE3();
  const Impl::Node& n = impl_->nodes.back();
  const double g = wrapAngle(n.x[3] - n.yaw_odom);
  const Eigen::Matrix3d R = rotationZ(g);
  return SE3(R, Eigen::Vector3d(n.x[0], n.x[1], n.x[2]) - R * n.T_odom_B.translation());
}

}  // namespace dlvins::loop
