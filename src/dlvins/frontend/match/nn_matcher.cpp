#include "dlvins/frontend/match/nn_matcher.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"

namespace dlvins::frontend {

NnMatcher::NnMatcher(const MatcherOptions& options) : ratio_(options.ratio) {
  config::validateOptions("matcher", options);
}

std::vector<std::vector<Match>> NnMatcher::matchBatch(
    const std::vector<std::pair<const MatchFeatures*, const MatchFeatures*>>& pairs) {
  std::vector<std::vector<Match>> out;
  out.reserve(pairs.size());
  for (const auto& [a, b] : pairs) out.push_back(matchPair(*a, *b));
  return out;
}

std::vector<Match> NnMatcher::matchPair(const MatchFeatures& a, const MatchFeatures& b) {
  const Eigen::Index n = static_cast<Eigen::Index>(a.size()), m = static_cast<Eigen::Index>(b.size());
  if (n < 2 || m < 2) return {};
  if (a.descriptors.rows() != n || b.descriptors.rows() != m)
    throw InputError(fmt::format("descriptors for {} and {} keypoints, given {} and {} rows", n, m,
                                 a.descriptors.rows(), b.descriptors.rows()),
                     {"", 0, "descriptors"});
  if (a.descriptors.cols() == 0 || a.descriptors.cols() != b.descriptors.cols())
    throw InputError(fmt::format("descriptor sizes {} and {} do not match (or are zero)", a.descriptors.cols(),
                                 b.descriptors.cols()),
                     {"", 0, "descriptors"});
  // For unit descriptors |x - y|^2 = 2 - 2 x.y; the distance is computed from it for any norm
  // below by adding the squared norms.
  similarity_.noalias() = a.descriptors * b.descriptors.transpose();
  const Eigen::VectorXf na = a.descriptors.rowwise().squaredNorm(), nb = b.descriptors.rowwise().squaredNorm();
  const auto dist = [&](Eigen::Index i, Eigen::Index j) {
    return std::sqrt(std::max(0.0f, na(i) + nb(j) - 2.0f * similarity_(i, j)));
  };
  // Best and second-best per row and per column: the nearest of `outer` row k among `inner`
  // candidates and its distance ratio to the second nearest.
  constexpr float inf = std::numeric_limits<float>::infinity();
  const auto nearest = [&](Eigen::Index outer, Eigen::Index inner, bool rows, std::vector<Eigen::Index>& best,
                           std::vector<float>& ratio) {
    best.assign(static_cast<std::size_t>(outer), 0);
    ratio.assign(static_cast<std::size_t>(outer), 1.0f);
    for (Eigen::Index k = 0; k < outer; ++k) {
      float d1 = inf, d2 = inf;
      for (Eigen::Index l = 0; l < inner; ++l) {
        const float d = rows ? dist(k, l) : dist(l, k);
        if (d < d1) {
          d2 = d1;
          d1 = d;
          best[static_cast<std::size_t>(k)] = l;
        } else if (d < d2) {
          d2 = d;
        }
      }
      ratio[static_cast<std::size_t>(k)] = d2 > 0.0f ? d1 / d2 : 1.0f;
    }
  };
  std::vector<Eigen::Index> best_ab, best_ba;
  std::vector<float> ratio_ab, ratio_ba;
  nearest(n, m, true, best_ab, ratio_ab);
  nearest(m, n, false, best_ba, ratio_ba);
  std::vector<Match> out;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index j = best_ab[i];
    if (best_ba[j] != i) continue;
    const float r = std::max(ratio_ab[i], ratio_ba[j]);
    if (!(r < ratio_)) continue;
    out.push_back({static_cast<int>(i), static_cast<int>(j), 1.0f - r});
  }
  return out;
}

}  // namespace dlvins::frontend
