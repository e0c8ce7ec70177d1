#include "dlvins/loop/vlad/vlad_training.h"

#include <algorithm>
#include <cstring>
#include <random>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/dinov2.h"
#include "dlvins/io/image_io.h"

namespace dlvins::loop {

VladVocabulary trainVladVocabulary(dnn::Dinov2& net, const std::vector<std::filesystem::path>& images,
                                   const VladTrainOptions& options, const VladTrainProgress& progress) {
  const auto d = static_cast<std::size_t>(net.featureDim());
  std::mt19937_64 rng(options.seed ^ 0x9E3779B97F4A7C15ull);
  std::vector<float> sample;  // reservoir, rows of d
  std::vector<float> features;
  std::size_t seen = 0;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const Image8U image = io::readGrayImage(images[i]);
    int rows = 0, cols = 0;
    net.patchFeatures(image, features, rows, cols);
    for (std::size_t r = 0; r < features.size() / d; ++r, ++seen) {
      const float* f = features.data() + r * d;
      if (options.max_features == 0 || seen < options.max_features) {
        sample.insert(sample.end(), f, f + d);
      } else {  // Algorithm R: row `seen` replaces a random kept row with probability max / (seen + 1)
        const std::uint64_t j = rng() % (seen + 1);
        if (j < options.max_features) std::memcpy(sample.data() + j * d, f, d * sizeof(float));
      }
    }
    if (progress) progress(i + 1, images.size());
  }
  VladVocabulary v = VladVocabulary::fit(sample, static_cast<int>(d), options.k, options.iterations, options.seed);
  const auto& o = net.options();
  v.setFeatures(fmt::format("{} layer {} {}{} width {}", net.file().stem().string(), o.layer, o.facet,
                            o.normalize ? "" : " unnormalized", o.input_width));
  return v;
}

}  // namespace dlvins::loop
