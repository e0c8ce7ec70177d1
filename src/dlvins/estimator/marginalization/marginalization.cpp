#include "dlvins/estimator/marginalization/marginalization.h"

#include <algorithm>
#include <map>
#include <set>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "dlvins/core/so3.h"
#include "dlvins/estimator/pose_manifold.h"

namespace dlvins::estimator {
namespace {

/// Tangent difference x [-] x0 of one block.
Eigen::VectorXd minus(const double* x, const std::vector<double>& x0, int size) {
  Eigen::VectorXd d(tangentSize(size));
  if (size == 7) {
    d.head<3>() = Eigen::Map<const Eigen::Vector3d>(x) - Eigen::Map<const Eigen::Vector3d>(x0.data());
    const Eigen::Map<const Eigen::Quaterniond> q(x + 3), q0(x0.data() + 3);
    // Same first-order convention as VINS (2 vec(q0^-1 q)) would differ at second order; the log
    // is exact and matches PoseManifold::Minus.
    d.tail<3>() = so3::log(q0.conjugate() * q);
  } else {
    for (int k = 0; k < size; ++k) d[k] = x[k] - x0[static_cast<std::size_t>(k)];
  }
  return d;
}

}  // namespace

void Marginalization::add(MarginalizationTerm term) { terms_.push_back(std::move(term)); }

bool Marginalization::marginalize() {
  // The terms are needed only here: released on every return (see the header).
  struct Release {
    std::vector<MarginalizationTerm>& terms;
    ~Release() { std::vector<MarginalizationTerm>().swap(terms); }
  } release{terms_};
  // Order the blocks: dropped scalars that share no term with another dropped scalar (landmark
  // inverse depths: their block of H is diagonal), the other dropped blocks, then the kept ones,
  // each in first-seen order.
  std::vector<double*> scalars, dropped, kept;
  std::map<double*, int> sizes;
  std::set<double*> is_dropped;
  for (const auto& t : terms_) {
    const auto& bs = t.cost->parameter_block_sizes();
    for (std::size_t k = 0; k < t.parameters.size(); ++k) sizes[t.parameters[k]] = bs[k];
    for (const int d : t.dropped) is_dropped.insert(t.parameters[static_cast<std::size_t>(d)]);
  }
  std::set<double*> coupled;  // dropped scalars that meet another dropped scalar in a term
  for (const auto& t : terms_) {
    std::vector<double*> in_term;
    for (double* p : t.parameters)
      if (is_dropped.count(p) && sizes[p] == 1) in_term.push_back(p);
    if (in_term.size() > 1) coupled.insert(in_term.begin(), in_term.end());
  }
  std::set<double*> seen;
  for (const auto& t : terms_)
    for (double* p : t.parameters)
      if (seen.insert(p).second) {
        if (!is_dropped.count(p))
          kept.push_back(p);
        else if (sizes[p] == 1 && !coupled.count(p))
          scalars.push_back(p);
        else
          dropped.push_back(p);
      }
  if (kept.empty()) return false;
  std::map<double*, int> offset;
  const int l = static_cast<int>(scalars.size());
  for (int i = 0; i < l; ++i) offset[scalars[static_cast<std::size_t>(i)]] = i;
  int m = l;
  for (double* p : dropped) {
    offset[p] = m;
    m += tangentSize(sizes[p]);
  }
  int n = 0;
  for (double* p : kept) {
    offset[p] = m + n;
    n += tangentSize(sizes[p]);
  }
  // The other blocks each scalar meets in a term: the only non-zero entries of its row of H.
  std::vector<std::set<double*>> neighbours(static_cast<std::size_t>(l));
  for (const auto& t : terms_)
    for (double* p : t.parameters)
      if (offset[p] < l)
        for (double* q : t.parameters)
          if (q != p) neighbours[static_cast<std::size_t>(offset[p])].insert(q);

  // Normal equations H dx = b with b = -J^T r, over tangent coordinates.
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m + n, m + n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(m + n);
  for (const auto& t : terms_) {
    const auto& bs = t.cost->parameter_block_sizes();
    const int rows = t.cost->num_residuals();
    Eigen::VectorXd r(rows);
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Ja(bs.size());
    std::vector<double*> jac_ptrs(bs.size());
    for (std::size_t k = 0; k < bs.size(); ++k) {
      Ja[k].resize(rows, bs[k]);
      jac_ptrs[k] = Ja[k].data();
    }
    t.cost->Evaluate(t.parameters.data(), r.data(), jac_ptrs.data());
    // Tangent Jacobians: ambient Jacobian times the manifold's plus Jacobian.
    std::vector<Eigen::MatrixXd> Jt(bs.size());
    for (std::size_t k = 0; k < bs.size(); ++k) {
      if (bs[k] == 7) {
        Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
        PoseManifold().PlusJacobian(t.parameters[k], P.data());
        Jt[k] = Ja[k] * P;
      } else {
        Jt[k] = Ja[k];
      }
    }
    if (t.loss) {
      // Robust loss: rescale as Ceres does (first-order Triggs correction, rho'' ignored).
      double rho[3];
      t.loss->Evaluate(r.squaredNorm(), rho);
      const double s = std::sqrt(std::max(rho[1], 0.0));
      r *= s;
      for (auto& J : Jt) J *= s;
    }
    for (std::size_t a = 0; a < bs.size(); ++a) {
      const int ia = offset[t.parameters[a]];
      b.segment(ia, Jt[a].cols()) -= Jt[a].transpose() * r;
      for (std::size_t c = 0; c < bs.size(); ++c) {
        const int ic = offset[t.parameters[c]];
        H.block(ia, ic, Jt[a].cols(), Jt[c].cols()) += Jt[a].transpose() * Jt[c];
      }
    }
  }

  // Schur complement onto the kept blocks, first of the scalars one by one (a rank-one update of
  // only the blocks each one meets, instead of dense products over all of them), then of the other
  // dropped blocks. Exact as the pseudo-inverse of the whole dropped block when that is
  // regular; a scalar without information (<= eps) drops out as its zero eigenvalue would.
  const double eps = 1e-8;
  for (int i = 0; i < l; ++i) {
    const double d = H(i, i);
    if (!(d > eps)) continue;
    const auto& nb = neighbours[static_cast<std::size_t>(i)];
    for (double* a : nb) {
      const int ia = offset[a], na = tangentSize(sizes[a]);
      const Eigen::VectorXd ha = H.block(ia, i, na, 1) / d;
      b.segment(ia, na) -= ha * b(i);
      for (double* c : nb) {
        const int ic = offset[c], nc = tangentSize(sizes[c]);
        H.block(ia, ic, na, nc) -= ha * H.block(i, ic, 1, nc);
      }
    }
  }
  const int q = m - l;  // the other dropped blocks
  Eigen::MatrixXd Hkk = H.bottomRightCorner(n, n);
  Eigen::VectorXd bk = b.tail(n);
  if (q > 0) {
    const Eigen::MatrixXd Hpp = 0.5 * (H.block(l, l, q, q) + H.block(l, l, q, q).transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hpp);
    const Eigen::VectorXd inv = (es.eigenvalues().array() > eps).select(es.eigenvalues().array().inverse(), 0.0);
    const Eigen::MatrixXd Hpp_inv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
    const Eigen::MatrixXd Hkp = H.block(m, l, n, q);
    Hkk -= Hkp * Hpp_inv * H.block(l, m, q, n);
    bk -= Hkp * Hpp_inv * b.segment(l, q);
  }
  // Factor the prior's information, Hkk = J^T J and bk = -J^T r0, by a pivoted LDLT,
  // Hkk = P^T L D L^T P, so J = D^1/2 L^T P and r0 = -D^-1/2 L^-1 P bk: about 30x cheaper than
  // the eigen-decomposition VINS uses (n of 250 here). Pivots without information (<= eps; the
  // pivoting puts them last) give zero rows, as zero eigenvalues would.
  const Eigen::MatrixXd Hs = 0.5 * (Hkk + Hkk.transpose());
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(Hs);
  const Eigen::VectorXd D = ldlt.vectorD();
  const Eigen::VectorXd sqrt_d = (D.array() > eps).select(D.array().max(eps).sqrt(), 0.0);
  const Eigen::VectorXd inv_sqrt_d = (D.array() > eps).select(D.array().max(eps).rsqrt(), 0.0);
  const Eigen::PermutationMatrix<Eigen::Dynamic> P(ldlt.transpositionsP());
  J_ = sqrt_d.asDiagonal() * Eigen::MatrixXd(ldlt.matrixU()) * P;
  Eigen::VectorXd z = P * bk;
  ldlt.matrixL().solveInPlace(z);
  r_ = -(inv_sqrt_d.asDiagonal() * z);

  kept_ = kept;
  kept_sizes_.clear();
  x0_.clear();
  for (double* p : kept) {
    kept_sizes_.push_back(sizes[p]);
    x0_.emplace_back(p, p + sizes[p]);
  }
  return true;
}

MarginalizationFactor::MarginalizationFactor(std::shared_ptr<const Marginalization> prior) : prior_(std::move(prior)) {
  for (const int s : prior_->keptSizes()) mutable_parameter_block_sizes()->push_back(s);
  set_num_residuals(static_cast<int>(prior_->residual().size()));
}

bool MarginalizationFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const auto& sizes = prior_->keptSizes();
  const int n = static_cast<int>(prior_->residual().size());
  Eigen::VectorXd dx(n);
  int off = 0;
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    const int ts = tangentSize(sizes[k]);
    dx.segment(off, ts) = minus(parameters[k], prior_->linearizationPoint()[k], sizes[k]);
    off += ts;
  }
  Eigen::Map<Eigen::VectorXd> r(residuals, n);
  r = prior_->residual() + prior_->jacobian() * dx;
  if (!jacobians) return true;
  off = 0;
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    const int ts = tangentSize(sizes[k]);
    if (jacobians[k]) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[k], n, sizes[k]);
      const Eigen::MatrixXd Jt = prior_->jacobian().middleCols(off, ts);
      if (sizes[k] == 7) {
        // d Minus(x, x0) / dx for the rotation is Jr^-1(log(q0^-1 q)) times the tangent lift.
        const Eigen::Map<const Eigen::Quaterniond> q(parameters[k] + 3);
        const Eigen::Vector3d phi = dx.segment<3>(off + 3);
        J.leftCols(3) = Jt.leftCols(3);
        J.rightCols(4) = 4.0 * Jt.rightCols(3) * so3::rightJacobianInverse(phi) * quaternionPlusJacobian(q).transpose();
      } else {
        J = Jt;
      }
    }
    off += ts;
  }
  return true;
}

}  // namespace dlvins::estimator
