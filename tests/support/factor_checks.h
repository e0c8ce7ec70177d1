#pragma once
/// \file
/// Helpers for factor tests: pose blocks from SE3, and an entry-wise comparison of a cost
/// function's analytic tangent Jacobians with Ceres's numeric ones (GradientChecker).

#include <string>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/manifold.h>

#include "dlvins/core/se3.h"

namespace dlvins::testing {

/// [p, q_xyzw] of T.
void setPose(double* block, const SE3& T);

/// Relative tolerance `relative` per entry, with an absolute floor `absolute` for entries that
/// are zero by structure (finite differences leave ~1e-13 there).
void expectJacobiansMatch(const ceres::CostFunction& cost, const std::vector<const ceres::Manifold*>& manifolds,
                          const double* const* parameters, double relative, double absolute, const std::string& label);

}  // namespace dlvins::testing
