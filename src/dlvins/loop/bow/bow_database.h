#pragma once
/// \file
/// Keyframes' bag-of-words vectors behind an inverted index (word -> entries holding it), queried
/// by L1 score.

#include <cstdint>
#include <vector>

#include "dlvins/loop/bow/bow_vector.h"
#include "dlvins/loop/bow/vocabulary.h"

namespace dlvins::loop {

class BowDatabase {
 public:
  /// The vocabulary must outlive the database (it is referenced, not copied).
  explicit BowDatabase(const Vocabulary& vocabulary);

  /// Inverted index. Entry ids are the caller's (keyframe ids); each id at most once.
  /// std::invalid_argument on a repeated id or a word outside the vocabulary.
  void add(std::uint64_t entry, const BowVector& bow);  ///< inverted index

  struct Result {
    std::uint64_t entry;
    double score;  ///< Vocabulary::score of the query and the entry, in (0, 1]
  };
  /// Best `max_results` entries by score, only entries with id < `before` (the newest ones are excluded by the caller).
  /// Only entries sharing a word with the query (score > 0); ties by ascending id. The scores are
  /// exactly Vocabulary::score (the sum over shared words of min(query, entry) weights,
  /// accumulated through the inverted index). Thread-safe against other queries, not against add.
  std::vector<Result> query(const BowVector& bow, std::size_t max_results, std::uint64_t before) const;

  std::size_t size() const { return entries_.size(); }
  const Vocabulary& vocabulary() const { return *vocabulary_; }

 private:
  struct Posting {
    std::uint32_t index;  ///< into entries_
    float weight;
  };
  const Vocabulary* vocabulary_;
  std::vector<std::vector<Posting>> inverted_;  ///< per word
  std::vector<std::uint64_t> entries_;          ///< ids in insertion order
  std::vector<std::uint64_t> sorted_ids_;       ///< for the repeated-id check
};

}  // namespace dlvins::loop
