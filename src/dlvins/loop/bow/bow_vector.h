#pragma once
/// \file
/// What a vocabulary makes of an image's descriptors: a sparse bag-of-words vector and a direct
/// index (features grouped by vocabulary node, for matching).

#include <cstdint>
#include <utility>
#include <vector>

namespace dlvins::loop {

/// Index of a word (a leaf of the vocabulary tree), in [0, Vocabulary::words()).
using WordId = std::uint32_t;

/// TF-IDF weights of the words an image holds.
struct BowVector {
  /// (word, weight), sorted by word id, weights > 0 and summing to 1 (L1-normalized); empty when
  /// no descriptor fell on a word of non-zero weight.
  std::vector<std::pair<WordId, float>> words;
};

/// Direct index: node id at `direct_level` -> indices of the features under that node (for matching).
/// Sorted by node id; feature indices ascending (positions in the descriptor list transformed).
using FeatureVector = std::vector<std::pair<std::uint32_t, std::vector<std::uint32_t>>>;

}  // namespace dlvins::loop
