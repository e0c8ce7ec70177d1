// anyloc: DINOv2 ViT-S/14 dense features aggregated by VLAD, brute-force cosine retrieval (AnyLoc).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/dinov2.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/loop/loop_closer.h"
#include "dlvins/loop/place_recognizer.h"
#include "dlvins/loop/vlad/vlad.h"

namespace dlvins::loop {
namespace {

class VladRecognizer final : public PlaceRecognizer {
 public:
  VladRecognizer(std::unique_ptr<dnn::Dinov2> net, VladVocabulary vocabulary, double tau_sim)
      : net_(std::move(net)),
        vocabulary_(std::move(vocabulary)),
        database_(vocabulary_.descriptorSize()),
        tau_sim_(tau_sim) {}

  std::vector<Candidate> queryAndAdd(std::uint64_t entry, const Image8U& image, const DescriptorSet&,
                                     std::uint64_t before, std::size_t max_results) override {
    int rows = 0, cols = 0;
    net_->patchFeatures(image, features_, rows, cols);
    vocabulary_.aggregate(features_.data(), static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols), descriptor_);
    std::vector<Candidate> out;
    if (before > 0)
      for (const auto& r : database_.query(descriptor_, max_results, before, tau_sim_))
        out.push_back({r.entry, r.similarity});
    database_.add(entry, descriptor_);
    return out;
  }

 private:
  std::unique_ptr<dnn::Dinov2> net_;
  VladVocabulary vocabulary_;
  VladDatabase database_;
  double tau_sim_;
  std::vector<float> features_, descriptor_;
};

}  // namespace

std::unique_ptr<PlaceRecognizer> makeVladRecognizer(const LoopOptions& o) {
  auto net = dnn::Dinov2::load(dnn::Dinov2::resolveCheckpoint(o.dinov2, o.models_dir, "loop.dinov2"), o.anyloc);
  std::filesystem::path file = o.vlad;
  if (file.empty()) {
    for (const auto& root : dnn::modelRoots(o.models_dir))
      if (std::filesystem::exists(root / kDefaultVladFile)) {
        file = root / kDefaultVladFile;
        break;
      }
    if (file.empty())
      throw InputError(fmt::format("no VLAD centres found ({} in the model roots); fit them on images of the domain "
                                   "with `dlvins vocab train --vlad --images DIR... --out FILE` and pass "
                                   "--set loop.vlad=FILE",
                                   kDefaultVladFile),
                       {"", 0, "loop.vlad"});
  }
  VladVocabulary vocabulary = VladVocabulary::load(file, net->featureDim());
  spdlog::info("anyloc: {} with VLAD centres {} (k {}, fitted on: {})", net->file().string(), file.string(),
               vocabulary.k(), vocabulary.features().empty() ? "unknown" : vocabulary.features());
  return std::make_unique<VladRecognizer>(std::move(net), std::move(vocabulary), o.tau_sim);
}

}  // namespace dlvins::loop
