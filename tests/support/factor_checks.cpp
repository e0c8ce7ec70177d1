#include "support/factor_checks.h"

#include <algorithm>
#include <cmath>

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include "dlvins/estimator/pose_manifold.h"

namespace dlvins::testing {

void setPose(double* block, const SE3& T) { estimator::writePoseBlock(block, T.quaternion(), T.translation()); }

void expectJacobiansMatch(const ceres::CostFunction& cost, const std::vector<const ceres::Manifold*>& manifolds,
                          const double* const* parameters, double relative, double absolute, const std::string& label) {
  const ceres::GradientChecker checker(&cost, &manifolds, ceres::NumericDiffOptions());
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(parameters, relative, &results);
  ASSERT_EQ(results.local_jacobians.size(), manifolds.size()) << label;
  for (std::size_t k = 0; k < results.local_jacobians.size(); ++k) {
    const auto& a = results.local_jacobians[k];
    const auto& num = results.local_numeric_jacobians[k];
    for (Eigen::Index r = 0; r < a.rows(); ++r)
      for (Eigen::Index c = 0; c < a.cols(); ++c)
        EXPECT_NEAR(a(r, c), num(r, c), relative * std::max(std::abs(a(r, c)), std::abs(num(r, c))) + absolute)
            << label << " block " << k << " row " << r << " col " << c;
  }
}

}  // namespace dlvins::testing
