#pragma once
/// \file
/// Mutual nearest neighbour with Lowe's ratio test on L2-normalized descriptors: the matcher that
/// needs no weights (`*_nn` front-ends, `dlvins match --matcher nn`).

#include <Eigen/Core>

#include "dlvins/frontend/matcher.h"

namespace dlvins::frontend {

class NnMatcher final : public Matcher {
 public:
  explicit NnMatcher(const MatcherOptions& options);
  std::string name() const override { return "nn"; }
  /// Pairs (i, j) that are each other's nearest neighbour (Euclidean descriptor distance) and whose
  /// nearest distance is below `ratio` x the second nearest, in both directions. Score: 1 - that
  /// ratio (the larger of the two directions' ratios).
  std::vector<std::vector<Match>> matchBatch(
      const std::vector<std::pair<const MatchFeatures*, const MatchFeatures*>>& pairs) override;

 private:
  std::vector<Match> matchPair(const MatchFeatures& a, const MatchFeatures& b);
  double ratio_;
  Eigen::MatrixXf similarity_;  // reused between calls
};

}  // namespace dlvins::frontend
