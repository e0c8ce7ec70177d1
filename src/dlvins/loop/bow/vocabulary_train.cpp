// Vocabulary::train: hierarchical k-majority clustering, breadth first, then idf weights.
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/core/split_mix64.h"
#include "dlvins/loop/bow/vocabulary.h"

namespace dlvins::loop {
namespace {

constexpr int kMaxRounds = 30;  ///< k-majority rounds per node at most
constexpr int kMaxLevels = 16;

/// Up to `limit` + 1 distinct descriptors of `members` (in order of first appearance): enough to
/// tell whether a node has more than `limit`.
std::vector<std::uint32_t> distinctUpTo(const std::vector<BriefDescriptor>& all,
                                        const std::vector<std::uint32_t>& members, std::size_t limit) {
  std::vector<std::uint32_t> distinct;
  for (const std::uint32_t m : members) {
    bool seen = false;
    for (const std::uint32_t d : distinct)
      if (all[d] == all[m]) {
        seen = true;
        break;
      }
    if (seen) continue;
    distinct.push_back(m);
    if (distinct.size() > limit) break;
  }
  return distinct;
}

struct Clusters {
  std::vector<BriefDescriptor> centres;
  std::vector<std::vector<std::uint32_t>> members;
};

/// k-majority of `members` (more than k distinct descriptors) with k-means++ seeding.
Clusters kMajority(const std::vector<BriefDescriptor>& all, const std::vector<std::uint32_t>& members, int k,
                   SplitMix64& rng) {
  const std::size_t n = members.size();
  // k-means++ seeding: each further centre drawn with probability proportional to the squared
  // Hamming distance to the nearest centre chosen so far.
  std::vector<BriefDescriptor> centres;
  centres.push_back(all[members[rng.below(n)]]);
  std::vector<double> d2(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double d = hammingDistance(all[members[i]], centres[0]);
    d2[i] = d * d;
  }
  while (centres.size() < static_cast<std::size_t>(k)) {
    double total = 0.0;
    for (const double v : d2) total += v;
    if (!(total > 0.0)) break;
    const double target = rng.uniform() * total;
    double acc = 0.0;
    std::size_t pick = n - 1;
    for (std::size_t i = 0; i < n; ++i) {
      acc += d2[i];
      if (acc > target && d2[i] > 0.0) {
        pick = i;
        break;
      }
    }
    while (d2[pick] == 0.0) --pick;  // rounding at the end of the sum: the last non-zero one
    centres.push_back(all[members[pick]]);
    for (std::size_t i = 0; i < n; ++i) {
      const double d = hammingDistance(all[members[i]], centres.back());
      d2[i] = std::min(d2[i], d * d);
    }
  }

  const std::size_t kc = centres.size();
  std::vector<std::uint32_t> assignment(n, std::numeric_limits<std::uint32_t>::max());
  std::vector<std::uint32_t> counts(kc * 256), sizes(kc);
  for (int round = 0; round < kMaxRounds; ++round) {
    bool changed = false;
    for (std::size_t i = 0; i < n; ++i) {
      const BriefDescriptor& d = all[members[i]];
      std::uint32_t best = 0;
      int best_d = hammingDistance(d, centres[0]);
      for (std::size_t c = 1; c < kc; ++c) {
        const int dist = hammingDistance(d, centres[c]);
        if (dist < best_d) {
          best_d = dist;
          best = static_cast<std::uint32_t>(c);
        }
      }
      if (assignment[i] != best) {
        assignment[i] = best;
        changed = true;
      }
    }
    if (!changed) break;
    std::fill(counts.begin(), counts.end(), 0u);
    std::fill(sizes.begin(), sizes.end(), 0u);
    for (std::size_t i = 0; i < n; ++i) {
      std::uint32_t* c = &counts[assignment[i] * 256];
      ++sizes[assignment[i]];
      const BriefDescriptor& d = all[members[i]];
      for (int w = 0; w < 4; ++w)
        for (std::uint64_t bits = d[w]; bits; bits &= bits - 1) ++c[w * 64 + std::countr_zero(bits)];
    }
    for (std::size_t c = 0; c < kc; ++c) {
      if (sizes[c] == 0) continue;  // keeps its centre; dropped at the end if still empty
      BriefDescriptor m{};
      for (int j = 0; j < 256; ++j)
        if (2 * counts[c * 256 + j] > sizes[c]) m[j >> 6] |= std::uint64_t{1} << (j & 63);
      centres[c] = m;
    }
  }

  Clusters out;
  std::vector<std::vector<std::uint32_t>> groups(kc);
  for (std::size_t i = 0; i < n; ++i) groups[assignment[i]].push_back(members[i]);
  for (std::size_t c = 0; c < kc; ++c) {
    if (groups[c].empty()) continue;
    out.centres.push_back(centres[c]);
    out.members.push_back(std::move(groups[c]));
  }
  return out;
}

}  // namespace

class VocabularyTrainer {
 public:
  static Vocabulary run(const std::vector<std::vector<BriefDescriptor>>& images, int k, int levels,
                        std::uint64_t seed) {
    Vocabulary::checkShape(k, levels);
    std::vector<BriefDescriptor> all;
    std::size_t documents = 0;
    for (const auto& image : images) {
      all.insert(all.end(), image.begin(), image.end());
      if (!image.empty()) ++documents;
    }
    if (documents < 2 || all.size() > std::numeric_limits<std::uint32_t>::max())
      throw InputError(fmt::format("training needs descriptors from at least 2 images (got {} images with "
                                   "descriptors, {} descriptors)",
                                   documents, all.size()),
                       {"", 0, "images"});

    Vocabulary v;
    v.k_ = k;
    v.levels_ = levels;
    v.centres_.push_back(BriefDescriptor{});
    v.parent_.push_back(0);
    SplitMix64 rng{seed};

    struct Task {
      std::uint32_t node;
      std::vector<std::uint32_t> members;
    };
    std::vector<Task> level, next;
    level.push_back({0, std::vector<std::uint32_t>(all.size())});
    for (std::uint32_t i = 0; i < all.size(); ++i) level[0].members[i] = i;
    for (int depth = 0; depth < levels && !level.empty(); ++depth) {
      next.clear();
      for (Task& task : level) {
        const auto distinct = distinctUpTo(all, task.members, static_cast<std::size_t>(k));
        if (distinct.size() <= 1) continue;  // a leaf
        const auto add = [&](const BriefDescriptor& centre) {
          v.centres_.push_back(centre);
          v.parent_.push_back(task.node);
          return static_cast<std::uint32_t>(v.parent_.size() - 1);
        };
        if (distinct.size() <= static_cast<std::size_t>(k)) {
          for (const std::uint32_t d : distinct) add(all[d]);  // one leaf per distinct descriptor
          continue;
        }
        Clusters clusters = kMajority(all, task.members, k, rng);
        std::vector<std::uint32_t>().swap(task.members);
        for (std::size_t c = 0; c < clusters.centres.size(); ++c) {
          const std::uint32_t child = add(clusters.centres[c]);
          if (depth + 1 < levels && clusters.members[c].size() > 1)
            next.push_back({child, std::move(clusters.members[c])});
        }
      }
      std::swap(level, next);
    }
    if (const std::string why = v.finalize(); !why.empty())
      throw std::logic_error("vocabulary training built an inconsistent tree: " + why);

    // idf = ln(N / n_w): N images, n_w of them holding word w after transform.
    std::vector<std::uint32_t> holding(v.words(), 0), last(v.words(), std::numeric_limits<std::uint32_t>::max());
    for (std::size_t img = 0; img < images.size(); ++img)
      for (const auto& d : images[img]) {
        const WordId w = v.word(d);
        if (last[w] != img) {
          last[w] = static_cast<std::uint32_t>(img);
          ++holding[w];
        }
      }
    v.weights_.resize(v.words());
    const double n = static_cast<double>(documents);
    for (std::size_t w = 0; w < v.words(); ++w)
      v.weights_[w] = static_cast<float>(std::log(n / static_cast<double>(std::max<std::uint32_t>(1, holding[w]))));
    return v;
  }
};

void Vocabulary::checkShape(int k, int levels) {
  if (k < 2 || k > 255) throw InputError(fmt::format("k must be in [2, 255] (got {})", k), {"", 0, "k"});
  if (levels < 1 || levels > kMaxLevels || std::pow(static_cast<double>(k), levels) > 2147483648.0)
    throw InputError(fmt::format("levels must be in [1, {}] with k^levels at most 2^31 (got k {}, levels {})",
                                 kMaxLevels, k, levels),
                     {"", 0, "levels"});
}

Vocabulary Vocabulary::train(const std::vector<std::vector<BriefDescriptor>>& images, int k, int levels,
                             std::uint64_t seed) {
  return VocabularyTrainer::run(images, k, levels, seed);
}

}  // namespace dlvins::loop
