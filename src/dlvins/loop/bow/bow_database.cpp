#include "dlvins/loop/bow/bow_database.h"

#include <algorithm>
#include <stdexcept>

#include <fmt/format.h>

namespace dlvins::loop {

BowDatabase::BowDatabase(const Vocabulary& vocabulary) : vocabulary_(&vocabulary), inverted_(vocabulary.words()) {}

void BowDatabase::add(std::uint64_t entry, const BowVector& bow) {
  const auto at = std::lower_bound(sorted_ids_.begin(), sorted_ids_.end(), entry);
  if (at != sorted_ids_.end() && *at == entry)
    throw std::invalid_argument(fmt::format("BowDatabase: entry {} added twice", entry));
  for (const auto& [word, weight] : bow.words)
    if (word >= inverted_.size())
      throw std::invalid_argument(
          fmt::format("BowDatabase: word {} outside the vocabulary ({} words)", word, inverted_.size()));
  sorted_ids_.insert(at, entry);
  const auto index = static_cast<std::uint32_t>(entries_.size());
  entries_.push_back(entry);
  for (const auto& [word, weight] : bow.words) inverted_[word].push_back({index, weight});
}

std::vector<BowDatabase::Result> BowDatabase::query(const BowVector& bow, std::size_t max_results,
                                                    std::uint64_t before) const {
  std::vector<Result> results;
  if (max_results == 0 || entries_.empty()) return results;
  std::vector<double> score(entries_.size(), 0.0);
  std::vector<std::uint8_t> seen(entries_.size(), 0);
  std::vector<std::uint32_t> touched;
  for (const auto& [word, q] : bow.words) {
    if (word >= inverted_.size()) continue;
    for (const Posting& p : inverted_[word]) {
      if (entries_[p.index] >= before) continue;
      if (!seen[p.index]) {
        seen[p.index] = 1;
        touched.push_back(p.index);
      }
      score[p.index] += std::min(q, p.weight);
    }
  }
  results.reserve(touched.size());
  for (const std::uint32_t i : touched)
    if (score[i] > 0.0) results.push_back({entries_[i], std::min(1.0, score[i])});
  const auto better = [](const Result& a, const Result& b) {
    return a.score > b.score || (a.score == b.score && a.entry < b.entry);
  };
  const std::size_t n = std::min(max_results, results.size());
  std::partial_sort(results.begin(), results.begin() + static_cast<std::ptrdiff_t>(n), results.end(), better);
  results.resize(n);
  return results;
}

}  // namespace dlvins::loop
