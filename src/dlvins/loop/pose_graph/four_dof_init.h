#pragma once
/// \file
/// A closed-form starting point for the 4-DoF pose graph, so that the Levenberg-Marquardt solve that
/// follows needs one or two iterations instead of eight to ten. With yaw one-dimensional the yaw part
/// of every edge is linear in the yaws (about the current wrapped residual), and with the yaws known
/// the translation part is linear in the positions (|R_i^T (t_j - t_i) - t_ij| = |t_j - t_i - R_i t_ij|,
/// isotropic weights). So: one sparse least-squares solve for the yaws, then one for the positions
/// (three right-hand sides, the same matrix pattern). It ignores how a yaw change moves the other
/// translation residuals (the coupling the joint solve restores) and any robust loss.

#include <array>
#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "dlvins/loop/pose_graph/four_dof_factor.h"

namespace dlvins::loop {

/// A node: its parameters [x, y, z, yaw] (updated in place), its odometry tilt, fixed or not.
struct InitNode {
  std::array<double, 4>* x = nullptr;
  const Eigen::Matrix3d* R_tilt = nullptr;
  bool fixed = false;
};

/// An edge between nodes i and j (indices into the node list) with its 4-DoF measurement and weights.
struct InitEdge {
  std::size_t i = 0, j = 0;
  const FourDofMeasurement* z = nullptr;
  double w_t = 1.0, w_yaw = 1.0;  ///< 1 / sigma [1/m, 1/rad]
};

/// Keeps its buffers between calls (the graph grows by a few nodes between solves).
class FourDofInitializer {
 public:
  /// Moves the free nodes to the decoupled least-squares solution; every connected part of the graph
  /// must hold a fixed node. Returns false (nodes untouched) when a sparse factorization fails.
  bool run(const std::vector<InitNode>& nodes, const std::vector<InitEdge>& edges);

 private:
  bool solve(const std::vector<InitEdge>& edges, bool yaw);
  std::vector<int> free_index_;  ///< node -> unknown (-1: fixed)
  std::vector<Eigen::Triplet<double>> triplets_;
  Eigen::SparseMatrix<double> A_;
  Eigen::MatrixXd b_, solution_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt_;
  const std::vector<InitNode>* nodes_ = nullptr;
};

}  // namespace dlvins::loop
