#pragma once
/// \file
/// Place recognition for the visual loop closer: BoW over BRIEF (bow) or DINOv2-VLAD (anyloc).
/// A recognizer keeps its own database of keyframe entries (0, 1, 2, ... in insertion order).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dlvins/core/image.h"
#include "dlvins/loop/verification.h"

namespace dlvins::io {
struct Rig;
}

namespace dlvins::loop {

struct LoopOptions;

class PlaceRecognizer {
 public:
  struct Candidate {
    std::uint64_t entry = 0;
    double similarity = 0.0;
  };
  virtual ~PlaceRecognizer() = default;
  /// Candidates for keyframe `entry` (the next entry id) among entries < `before`, best first, at most
  /// `max_results`, above the recognizer's threshold; then stores the keyframe as `entry`.
  /// `image`: its cam0 image; `corners`: BRIEF descriptors of its GFTT corners.
  virtual std::vector<Candidate> queryAndAdd(std::uint64_t entry, const Image8U& image,
                                             const DescriptorSet& corners, std::uint64_t before,
                                             std::size_t max_results) = 0;
};

/// bow: the vocabulary from options.vocabulary or the model roots (InputError naming the file when
/// it is missing, corrupt or not of BRIEF descriptors).
std::unique_ptr<PlaceRecognizer> makeBowRecognizer(const LoopOptions& options);
/// Where the default VLAD centres lie inside a models root (dnn::modelRoots).
inline constexpr const char* kDefaultVladFile = "anyloc_vlad/dinov2_vits14_l10_value_c32.vlad";

/// anyloc: DINOv2 ViT-S/14 + VLAD centres (InputError naming the file when either is missing or
/// they do not fit each other).
std::unique_ptr<PlaceRecognizer> makeVladRecognizer(const LoopOptions& options);

}  // namespace dlvins::loop
