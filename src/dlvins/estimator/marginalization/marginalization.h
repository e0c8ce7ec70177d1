#pragma once
/// \file
/// Marginalization of states leaving the sliding window into a linear Gaussian prior (Schur
/// complement), as in VINS-Mono / OKVIS: the residual blocks touching the dropped states are
/// linearized, the dropped states are eliminated from the normal equations, and what remains is
/// a factor r(x) = r0 + J (x [-] x0) on the kept states.
/// Blocks of size 7 are poses (PoseManifold, tangent size 6); others are Euclidean.

#include <cstddef>
#include <memory>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <Eigen/Core>

namespace dlvins::estimator {

/// One residual block to linearize. `cost` is shared (the window may keep using it).
struct MarginalizationTerm {
  std::shared_ptr<const ceres::CostFunction> cost;
  std::shared_ptr<const ceres::LossFunction> loss;  ///< may be null
  std::vector<double*> parameters;                   ///< as in the problem
  std::vector<int> dropped;                          ///< indices into `parameters` to eliminate
};

class Marginalization {
 public:
  void add(MarginalizationTerm term);

  /// Linearizes every term at the current parameter values and eliminates the dropped blocks.
  /// Returns false when nothing is left to keep. Either way the terms are released afterwards
  /// (their costs, losses and parameter pointers): the prior is J, r0 and x0 alone. A kept term
  /// would pin what it refers to for as long as this prior lives, and a term that is itself the
  /// previous prior (MarginalizationFactor) would chain every prior of a run together, each with
  /// its J and its visual terms: 0.3-0.7 MB per frame (peak RSS 4.5 GB on a 6,000-frame stereo
  /// simulation), O(frames) in all.
  bool marginalize();
  /// Terms added and not yet consumed by marginalize() (0 after it).
  std::size_t pendingTerms() const { return terms_.size(); }

  /// Blocks the prior constrains, in the order of its parameter blocks.
  const std::vector<double*>& keptBlocks() const { return kept_; }
  const std::vector<int>& keptSizes() const { return kept_sizes_; }
  /// Values at linearization, per kept block (ambient storage).
  const std::vector<std::vector<double>>& linearizationPoint() const { return x0_; }
  const Eigen::MatrixXd& jacobian() const { return J_; }   ///< rows: tangent size of the kept blocks
  const Eigen::VectorXd& residual() const { return r_; }
  /// The prior's information matrix J^T J (for tests and diagnostics).
  Eigen::MatrixXd information() const { return J_.transpose() * J_; }

 private:
  std::vector<MarginalizationTerm> terms_;
  std::vector<double*> kept_;
  std::vector<int> kept_sizes_;
  std::vector<std::vector<double>> x0_;
  Eigen::MatrixXd J_;
  Eigen::VectorXd r_;
};

/// The prior as a Ceres cost: residual r0 + J * Minus(x, x0), Jacobians lifted to ambient size.
class MarginalizationFactor final : public ceres::CostFunction {
 public:
  explicit MarginalizationFactor(std::shared_ptr<const Marginalization> prior);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  std::shared_ptr<const Marginalization> prior_;
};

/// Tangent size of a parameter block by our convention (7 -> 6 for poses).
inline int tangentSize(int ambient_size) { return ambient_size == 7 ? 6 : ambient_size; }

}  // namespace dlvins::estimator
