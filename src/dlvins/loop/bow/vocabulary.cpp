#include "dlvins/loop/bow/vocabulary.h"

#include <algorithm>

#include <fmt/format.h>

namespace dlvins::loop {

std::string Vocabulary::finalize() {
  const std::size_t n = parent_.size();
  if (n == 0 || centres_.size() != n) return "no root";
  if (n > 0x7fffffffu) return "too many nodes";
  first_child_.assign(n, 0);
  child_count_.assign(n, 0);
  depth_.assign(n, 0);
  node_word_.assign(n, kNoWord);
  word_node_.clear();
  parent_[0] = 0;
  for (std::size_t i = 1; i < n; ++i) {
    const std::uint32_t p = parent_[i];
    // Breadth-first order: parents precede their children and appear in non-decreasing order.
    if (p >= i || (i > 1 && p < parent_[i - 1]))
      return fmt::format("node {} has parent {} (not in breadth-first order)", i, p);
    if (child_count_[p] == 0) first_child_[p] = static_cast<std::uint32_t>(i);
    if (++child_count_[p] > static_cast<std::uint32_t>(k_))
      return fmt::format("node {} has more than k = {} children", p, k_);
    depth_[i] = static_cast<std::uint8_t>(depth_[p] + 1);
    if (depth_[i] > levels_) return fmt::format("node {} is deeper than levels = {}", i, levels_);
  }
  for (std::size_t i = 1; i < n; ++i)
    if (child_count_[i] == 0) {
      node_word_[i] = static_cast<WordId>(word_node_.size());
      word_node_.push_back(static_cast<std::uint32_t>(i));
    }
  return {};
}

std::uint32_t Vocabulary::descend(const BriefDescriptor& d, int direct_depth, std::uint32_t* direct_node) const {
  std::uint32_t node = 0;
  if (direct_node) *direct_node = 0;
  while (child_count_[node] > 0) {
    const std::uint32_t first = first_child_[node], end = first + child_count_[node];
    std::uint32_t best = first;
    int best_d = hammingDistance(d, centres_[first]);
    for (std::uint32_t c = first + 1; c < end; ++c) {
      const int dist = hammingDistance(d, centres_[c]);
      if (dist < best_d) {
        best_d = dist;
        best = c;
      }
    }
    node = best;
    if (direct_node && depth_[node] <= direct_depth) *direct_node = node;
  }
  return node;
}

WordId Vocabulary::word(const BriefDescriptor& descriptor) const {
  if (empty()) return 0;
  return node_word_[descend(descriptor, -1, nullptr)];
}

void Vocabulary::transform(const std::vector<BriefDescriptor>& descriptors, BowVector& bow) const {
  transformInto(descriptors, bow, nullptr, -1);
}

void Vocabulary::transform(const std::vector<BriefDescriptor>& descriptors, BowVector& bow, FeatureVector& direct,
                           int direct_levels_up) const {
  transformInto(descriptors, bow, &direct, std::max(0, levels_ - direct_levels_up));
}

void Vocabulary::transformInto(const std::vector<BriefDescriptor>& descriptors, BowVector& bow, FeatureVector* direct,
                               int direct_depth) const {
  std::vector<std::pair<WordId, float>>& w = bow.words;
  w.clear();
  if (direct) direct->clear();
  if (empty()) return;
  w.reserve(descriptors.size());
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;  // (node at direct_depth, feature)
  if (direct) pairs.reserve(descriptors.size());
  for (std::size_t i = 0; i < descriptors.size(); ++i) {
    std::uint32_t node = 0;
    const WordId id = node_word_[descend(descriptors[i], direct_depth, direct ? &node : nullptr)];
    if (!(weights_[id] > 0.0f)) continue;
    w.emplace_back(id, weights_[id]);
    if (direct) pairs.emplace_back(node, static_cast<std::uint32_t>(i));
  }
  std::sort(w.begin(), w.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::size_t out = 0;
  double total = 0.0;
  for (std::size_t i = 0; i < w.size(); ++i) {
    total += w[i].second;
    if (out > 0 && w[out - 1].first == w[i].first)
      w[out - 1].second += w[i].second;
    else
      w[out++] = w[i];
  }
  w.resize(out);
  for (auto& e : w) e.second = static_cast<float>(e.second / total);
  if (!direct) return;
  std::sort(pairs.begin(), pairs.end());
  for (const auto& [node, feature] : pairs) {
    if (direct->empty() || direct->back().first != node) direct->emplace_back(node, std::vector<std::uint32_t>{});
    direct->back().second.push_back(feature);
  }
}

double Vocabulary::score(const BowVector& a, const BowVector& b) {
  // For non-negative vectors with |a|_1 = |b|_1 = 1: 1 - 0.5 |a - b|_1 = sum_w min(a_w, b_w), and
  // only shared words contribute to the latter.
  double s = 0.0;
  auto i = a.words.begin(), j = b.words.begin();
  while (i != a.words.end() && j != b.words.end()) {
    if (i->first < j->first) {
      ++i;
    } else if (j->first < i->first) {
      ++j;
    } else {
      s += std::min(i->second, j->second);
      ++i;
      ++j;
    }
  }
  return std::clamp(s, 0.0, 1.0);
}

bool Vocabulary::operator==(const Vocabulary& o) const {
  return k_ == o.k_ && levels_ == o.levels_ && parent_ == o.parent_ && centres_ == o.centres_ && weights_ == o.weights_;
}

std::optional<std::filesystem::path> findDefaultVocabulary(const std::vector<std::filesystem::path>& roots) {
  for (const auto& root : roots) {
    std::error_code ec;
    const auto file = root / kDefaultVocabularyFile;
    if (std::filesystem::is_regular_file(file, ec)) return file;
  }
  return std::nullopt;
}

}  // namespace dlvins::loop
