#pragma once
/// \file
/// Fitting VLAD centres on DINOv2 patch features of a set of images (`dlvins vocab train --vlad`):
/// AnyLoc's vocabularies are k-means of the dense features of a domain's database images; no
/// official ViT-S/14 vocabulary exists, so dlvins fits its own. Torch-free.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <vector>

#include "dlvins/loop/vlad/vlad.h"

namespace dlvins::dnn {
class Dinov2;
}

namespace dlvins::loop {

struct VladTrainOptions {
  int k = 32;                         ///< centres (AnyLoc: 32)
  int iterations = 50;                ///< k-means rounds at most
  std::uint64_t seed = 1;             ///< k-means++ seeding and feature sampling
  std::size_t max_features = 100000;  ///< patch features kept for k-means (a uniform random subset), 0 = all
};

/// Progress callback: images done, images in all.
using VladTrainProgress = std::function<void(std::size_t done, std::size_t total)>;

/// Runs `net` on every image (io::readGrayImage), keeps a uniform random sample of at most
/// `max_features` patch features over all of them (reservoir sampling: one pass, fixed memory),
/// and fits the centres (VladVocabulary::fit). The vocabulary's features() names the checkpoint,
/// layer and facet. InputError naming an image that cannot be read, or (field "k") when the images
/// give fewer features than k.
VladVocabulary trainVladVocabulary(dnn::Dinov2& net, const std::vector<std::filesystem::path>& images,
                                   const VladTrainOptions& options, const VladTrainProgress& progress = {});

}  // namespace dlvins::loop
