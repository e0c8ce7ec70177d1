#include "dlvins/loop/pose_graph/four_dof_init.h"

namespace dlvins::loop {

bool FourDofInitializer::run(const std::vector<InitNode>& nodes, const std::vector<InitEdge>& edges) {
  nodes_ = &nodes;
  free_index_.assign(nodes.size(), -1);
  int n = 0;
  for (std::size_t k = 0; k < nodes.size(); ++k)
    if (!nodes[k].fixed) free_index_[k] = n++;
  if (n == 0) return true;
  A_.resize(n, n);
  if (!solve(edges, true)) return false;
  for (std::size_t k = 0; k < nodes.size(); ++k)
    if (free_index_[k] >= 0) (*nodes[k].x)[3] = wrapAngle((*nodes[k].x)[3] + solution_(free_index_[k], 0));
  if (!solve(edges, false)) return false;
  for (std::size_t k = 0; k < nodes.size(); ++k)
    if (free_index_[k] >= 0)
      for (int c = 0; c < 3; ++c) (*nodes[k].x)[static_cast<std::size_t>(c)] = solution_(free_index_[k], c);
  return true;
}

bool FourDofInitializer::solve(const std::vector<InitEdge>& edges, bool yaw) {
  const std::vector<InitNode>& nodes = *nodes_;
  // Yaw: unknowns are corrections d with residual r0 + d_j - d_i (r0 the current wrapped residual).
  // Position: unknowns are the positions, residual t_j - t_i - R_i t_ij. Both: sum_e w^2 (a_e x - c_e)^2
  // with a_e = e_j - e_i, so A = sum w^2 a a^T (a weighted graph Laplacian) and b = sum w^2 a c_e, the
  // fixed nodes' terms moved to b.
  const int cols = yaw ? 1 : 3;
  b_.setZero(A_.rows(), cols);
  triplets_.clear();
  for (const InitEdge& e : edges) {
    const std::array<double, 4>& xi = *nodes[e.i].x;
    const std::array<double, 4>& xj = *nodes[e.j].x;
    const double w2 = yaw ? e.w_yaw * e.w_yaw : e.w_t * e.w_t;
    Eigen::RowVector3d c;  // what x_j - x_i should be
    Eigen::RowVector3d known_i = Eigen::RowVector3d::Zero(), known_j = Eigen::RowVector3d::Zero();
    if (yaw) {
      c.setZero();
      c(0) = -wrapAngle(xj[3] - xi[3] - e.z->dyaw);  // d_j - d_i should cancel the residual; fixed d = 0
    } else {
      c = ((rotationZ(xi[3]) * *nodes[e.i].R_tilt) * e.z->t_ij).transpose();
      known_i << xi[0], xi[1], xi[2];
      known_j << xj[0], xj[1], xj[2];
    }
    const int fi = free_index_[e.i], fj = free_index_[e.j];
    if (fi >= 0) {
      triplets_.emplace_back(fi, fi, w2);
      b_.row(fi) -= w2 * c.head(cols);
      if (fj < 0) b_.row(fi) += w2 * known_j.head(cols);
    }
    if (fj >= 0) {
      triplets_.emplace_back(fj, fj, w2);
      b_.row(fj) += w2 * c.head(cols);
      if (fi < 0) b_.row(fj) += w2 * known_i.head(cols);
    }
    if (fi >= 0 && fj >= 0) {
      triplets_.emplace_back(fi, fj, -w2);
      triplets_.emplace_back(fj, fi, -w2);
    }
  }
  A_.setFromTriplets(triplets_.begin(), triplets_.end());
  if (yaw) ldlt_.analyzePattern(A_);  // the position matrix has the same pattern
  ldlt_.factorize(A_);
  if (ldlt_.info() != Eigen::Success) return false;
  solution_ = ldlt_.solve(b_);
  return ldlt_.info() == Eigen::Success && solution_.allFinite();
}

}  // namespace dlvins::loop
