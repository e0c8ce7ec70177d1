#pragma once
/// \file
/// VLAD (Jegou et al. 2010; Arandjelovic & Zisserman 2013, "All about VLAD") as AnyLoc builds its
/// global descriptor (demo/utilities.py, class VLAD, with its defaults): every patch feature is
/// L2-normalized (norm_descs), assigned hard to the centre of highest cosine similarity (the
/// vocabulary is a cosine k-means, fast_pytorch_kmeans mode "cosine"), its residual to that centre
/// (the centre as stored: a mean of unit features, not itself unit) summed per centre, every sum
/// L2-normalized (intra-normalization; centres no feature chose stay zero), the k blocks
/// concatenated and L2-normalized. K = 32 on 384-d ViT-S features gives 12,288-d. Torch-free.
///
/// Retrieval is brute force over all entries by cosine similarity: an int8 copy of every entry is
/// scanned (a quarter of the float bytes), and the entries whose similarity bounds can reach the
/// answer are re-ranked exactly in float, so results equal an exact float scan.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace dlvins::loop {

class VladVocabulary {
 public:
  VladVocabulary() = default;
  /// Centres [k x dim] row-major; `features` says what they were fitted on ("" = unknown).
  VladVocabulary(std::vector<float> centres, int k, int dim, std::string features = "");

  /// Spherical (cosine) k-means as AnyLoc's vocabulary: the rows of `features` [n x dim] are
  /// L2-normalized, assigned to the centre of highest cosine similarity, centres are the means of
  /// their members (not re-normalized, as AnyLoc's); k-means++ seeding on the cosine distance with
  /// a fixed `seed`; at most `iterations` rounds, fewer when no assignment changes. A centre left
  /// empty is re-seeded with the feature farthest from its own centre. InputError (field "k")
  /// for k < 1, fewer features than k, or a size that is not a multiple of dim.
  static VladVocabulary fit(const std::vector<float>& features, int dim, int k, int iterations = 50,
                            std::uint64_t seed = 1);

  /// dlvins's own file (a text header naming k, dim and the features, then float32 data); written
  /// atomically. InputError naming the file when it cannot be written.
  void save(const std::filesystem::path& file) const;
  /// dlvins's own file, or AnyLoc's c_centers.pt (torch.save of a [k, dim] tensor; the original
  /// and the plain copies in ../shared/models/anyloc_vlad/). InputError naming the file when it is
  /// missing, neither format, corrupt, or (expected_dim > 0) of another dimension (field "dim").
  static VladVocabulary load(const std::filesystem::path& file, int expected_dim = 0);

  int k() const { return k_; }
  int dim() const { return dim_; }
  /// Size of the descriptor aggregate() gives: k * dim.
  std::size_t descriptorSize() const { return static_cast<std::size_t>(k_) * static_cast<std::size_t>(dim_); }
  /// [k x dim] row-major, as stored.
  const std::vector<float>& centres() const { return centres_; }
  /// What the centres were fitted on, e.g. "dinov2_vits14_pretrain layer 10 value" ("" = unknown).
  const std::string& features() const { return features_; }
  void setFeatures(std::string features) { features_ = std::move(features); }

  /// The centre of highest cosine similarity to `feature` [dim] (the first on ties).
  int assign(const float* feature) const;
  /// The L2-normalized k*dim descriptor of one image's patch features [n x dim] (row-major).
  /// All zeros when n == 0.
  std::vector<float> aggregate(const float* features, std::size_t n) const;
  /// The same into `out` (resized, its memory reused).
  void aggregate(const float* features, std::size_t n, std::vector<float>& out) const;

 private:
  int k_ = 0;
  int dim_ = 0;
  std::vector<float> centres_;  // [k, dim] as stored
  std::vector<float> unit_;     // [k, dim] centres L2-normalized, for the cosine assignment
  std::string features_;
};

/// Brute-force cosine retrieval over VLAD descriptors.
class VladDatabase {
 public:
  explicit VladDatabase(std::size_t dim);

  /// Adds a descriptor of size dim() (normalized here; any scale). InputError (field
  /// "descriptor") for another size or a non-finite value.
  void add(std::uint64_t entry, const std::vector<float>& descriptor);

  struct Result {
    std::uint64_t entry;
    double similarity;  ///< cosine similarity in [-1, 1] (0 against an all-zero descriptor)
  };
  /// Entries with id < `before`, cosine similarity >= tau_sim, best first (equal similarities:
  /// smaller id first), at most max_results (0 = no limit). The same as an exact float scan.
  std::vector<Result> query(const std::vector<float>& descriptor, std::size_t max_results, std::uint64_t before,
                            double tau_sim) const;

  std::size_t size() const { return ids_.size(); }
  std::size_t dim() const { return dim_; }
  /// Entries re-ranked exactly by the last query (how well the int8 scan pruned).
  std::size_t lastReranked() const { return last_reranked_; }

 private:
  std::size_t dim_;
  std::vector<std::uint64_t> ids_;
  std::vector<std::int8_t> codes_;  // [size, dim] x / scale rounded, x unit
  std::vector<float> scales_;       // per entry
  std::vector<float> errors_;       // per entry ||x - scale * code||
  std::vector<float> exact_;        // [size, dim] the unit descriptors
  mutable std::size_t last_reranked_ = 0;
};

}  // namespace dlvins::loop
