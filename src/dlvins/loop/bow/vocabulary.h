#pragma once
/// \file
/// A bag-of-words vocabulary for binary descriptors, of our own (the idea of DBoW2 / Galvez-Lopez
/// and Tardos 2012, not its code or its file format): a tree of k branches and at most `levels`
/// levels built by hierarchical k-majority clustering, whose leaves are the words, each word
/// weighted by its inverse document frequency in the training images. An image's descriptors map
/// to words by descending the tree (nearest child in Hamming distance); its TF-IDF vector is the
/// L1-normalized sum of the idf weights of its descriptors' words, compared with the L1 score.
///
/// File format (version 1, little-endian), written by save() and read by load():
///   8 bytes  magic "DLVBOWvc"
///   u32      version (1)
///   u8 + n   descriptor type, length-prefixed ("brief256")
///   u32      descriptor bits (256)
///   u32 k, u32 levels, u32 node count N, u32 word count W
///   N - 1 x  (u32 parent, 32 bytes centre)   nodes 1..N-1 in breadth-first order (node 0 = root)
///   W x      f32 idf weight                  words = leaves in node order
///   u64      FNV-1a 64 of every byte before it
/// Node ids are these breadth-first indices: the children of a node are contiguous, and
/// `transform`'s direct index refers to them.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dlvins/loop/bow/bow_vector.h"
#include "dlvins/loop/bow/brief_descriptor.h"

namespace dlvins::loop {

/// The descriptor type of BriefExtractor's descriptors, as vocabulary files name it.
inline constexpr const char* kBrief256 = "brief256";

class Vocabulary {
 public:
  /// An empty vocabulary (no words; transform gives empty vectors).
  Vocabulary() = default;

  /// Hierarchical k-means (k-medians / k-majority for binary descriptors, k-means++ seeding), `levels` levels,
  /// IDF weights from the training images (one descriptor set per image).
  ///
  /// A node holding more than k distinct descriptors is split by k-majority (k-means++ seeding
  /// with Hamming distance, squared, as the weight; assignment to the nearest centre, lowest
  /// index on ties; each centre the bitwise majority of its members, a tie giving 0) until no
  /// assignment changes (at most 30 rounds); empty clusters are dropped. A node with k or fewer
  /// distinct descriptors gets one child per distinct descriptor; nodes at depth `levels` and
  /// nodes of a single distinct descriptor are leaves. The idf of a word is ln(N / n) for N
  /// training images of which n hold the word after transform (ln N when n = 0). Deterministic
  /// for a seed (single-threaded; our own SplitMix64 generator). InputError when k < 2 (field
  /// "k"), levels < 1 or k^levels above 2^31 (field "levels"), or there are no descriptors
  /// (field "images").
  static Vocabulary train(const std::vector<std::vector<BriefDescriptor>>& images, int k, int levels,
                          std::uint64_t seed = 1);

  /// The check of train's k and levels alone: InputError (field "k" or "levels") when out of range.
  static void checkShape(int k, int levels);

  /// Our own binary format (see the file comment), with magic, version, descriptor type and a
  /// checksum; written atomically. InputError naming the file when it cannot be written.
  void save(const std::filesystem::path& file) const;  ///< our own binary format, with magic, version, descriptor type
  /// InputError naming the file (and what is wrong: magic, version, descriptor type, truncated) on a bad file.
  /// The field names the part that is wrong: "magic", "version", "descriptor_type", "size"
  /// (truncated or trailing bytes), "checksum", "tree" (inconsistent structure).
  static Vocabulary load(const std::filesystem::path& file);

  /// The TF-IDF vector of `descriptors` and the direct index: for every descriptor whose word has
  /// a non-zero weight, its index under the node it passes at depth levels() - direct_levels_up
  /// (the root when that is <= 0; the word itself when the word is shallower). Thread-safe.
  void transform(const std::vector<BriefDescriptor>& descriptors, BowVector& bow, FeatureVector& direct,
                 int direct_levels_up = 4) const;
  /// The TF-IDF vector only.
  void transform(const std::vector<BriefDescriptor>& descriptors, BowVector& bow) const;
  /// The word a descriptor falls on (descending the tree); 0 for an empty vocabulary.
  WordId word(const BriefDescriptor& descriptor) const;

  /// L1 score in [0, 1] (DBoW2's L1: 1 - 0.5 * |a - b|_1 of normalized vectors).
  /// Computed as the sum over shared words of min(a_w, b_w), which equals it for L1-normalized
  /// vectors; 1 for identical non-empty vectors, 0 when no word is shared or a vector is empty.
  static double score(const BowVector& a, const BowVector& b);

  int k() const { return k_; }
  int levels() const { return levels_; }
  std::size_t words() const { return word_node_.size(); }
  /// "brief256".
  std::string descriptorType() const { return kBrief256; }
  bool empty() const { return word_node_.empty(); }

  /// Nodes of the tree, root included.
  std::size_t nodes() const { return parent_.size(); }
  /// The idf weight of a word.
  float weight(WordId word) const { return weights_[word]; }
  /// The centre of a word's node (the majority of its training descriptors).
  const BriefDescriptor& centre(WordId word) const { return centres_[word_node_[word]]; }
  /// The node id of a word (breadth-first index), and a node's depth (root = 0) and parent.
  std::uint32_t wordNode(WordId word) const { return word_node_[word]; }
  int depth(std::uint32_t node) const { return depth_[node]; }
  std::uint32_t parent(std::uint32_t node) const { return parent_[node]; }

  /// Same tree, centres and weights.
  bool operator==(const Vocabulary& other) const;

 private:
  /// Derives children, depths and words from parent_ (breadth-first order); "" or what is wrong.
  std::string finalize();
  /// The leaf node of a descriptor; `direct_depth` >= 0 also returns the node passed at that depth.
  std::uint32_t descend(const BriefDescriptor& d, int direct_depth, std::uint32_t* direct_node) const;
  /// transform(), with the direct index when `direct` is given (nodes at `direct_depth`).
  void transformInto(const std::vector<BriefDescriptor>& descriptors, BowVector& bow, FeatureVector* direct,
                     int direct_depth) const;

  int k_ = 0;
  int levels_ = 0;
  // Per node (breadth-first order, node 0 = root with a zero centre):
  std::vector<BriefDescriptor> centres_;
  std::vector<std::uint32_t> parent_;  ///< parent_[0] = 0
  std::vector<std::uint32_t> first_child_;
  std::vector<std::uint32_t> child_count_;
  std::vector<std::uint8_t> depth_;
  // Per word:
  std::vector<std::uint32_t> word_node_;
  std::vector<float> weights_;
  /// Per node: its word, or kNoWord for inner nodes.
  std::vector<WordId> node_word_;
  static constexpr WordId kNoWord = 0xffffffffu;

  friend class VocabularyTrainer;
};

/// Where the default vocabulary lies inside a models root (see dnn::modelRoots).
inline constexpr const char* kDefaultVocabularyFile = "bow/brief256_k10_l5.dlvbow";
/// The first `root / kDefaultVocabularyFile` that exists, in the order of `roots`.
std::optional<std::filesystem::path> findDefaultVocabulary(const std::vector<std::filesystem::path>& roots);

}  // namespace dlvins::loop
