#pragma once
/// \file
/// Error statistics with evo's definitions (numpy: population std, median of the sorted values).

#include <vector>

namespace dlvins::eval {

struct ErrorStats {
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double std = 0.0;  ///< population standard deviation (numpy's np.std)
  double min = 0.0;
  double max = 0.0;
  double sse = 0.0;  ///< sum of squared errors
  std::size_t count = 0;
};

/// All zero with count 0 for an empty input; NaN/inf propagate (callers test `allFinite`).
ErrorStats computeStats(const std::vector<double>& errors);

}  // namespace dlvins::eval
