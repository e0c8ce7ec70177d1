#include "dlvins/dnn/learned_extractors.h"

#include <mutex>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/learned_extractor.h"
#include "dlvins/dnn/lightglue_matcher.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/dnn/network_adapters.h"
#include "dlvins/dnn/xfeat.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/frontend/matcher.h"

namespace dlvins::dnn {
namespace {

/// The catalog entry for `options.model` (or `fallback`) that belongs to `family`.
const ModelInfo& variant(const frontend::ExtractorOptions& options, const std::string& fallback,
                         const std::string& family) {
  const std::string name = options.model.empty() ? fallback : options.model;
  if (name.rfind(family, 0) != 0)
    throw InputError(fmt::format("model '{}' is not a {} model", name, family), {"", 0, "extractor.model"});
  return modelInfo(name);
}

}  // namespace

void registerLearnedExtractors() {
  static std::once_flag once;
  std::call_once(once, [] {
    // One line per model family.
    frontend::registerExtractor("xfeat",
                                [](const frontend::ExtractorOptions& o) -> std::unique_ptr<frontend::Extractor> {
                                  const auto file = requireModelFile(variant(o, "xfeat", "xfeat"), o.models_dir);
                                  return std::make_unique<LearnedExtractor>(XFeat::fromFile(file), o);
                                },
                                "XFeat (Potje et al. 2024), LibTorch / oneDNN");
    frontend::registerExtractor(
        "superpoint", [](const frontend::ExtractorOptions& o) -> std::unique_ptr<frontend::Extractor> {
          const auto file = requireModelFile(variant(o, "superpoint", "superpoint"), o.models_dir);
          return std::make_unique<LearnedExtractor>(makeSuperPointNetwork(file), o);
        },
        "SuperPoint v1 (DeTone et al. 2018), LibTorch / oneDNN");
    // Default variant: aliked-n16 (the official / LightGlue default); configs/frontends/aliked_lk.yaml
    // picks aliked-t16, the fastest, for tracking.
    frontend::registerExtractor("aliked",
                                [](const frontend::ExtractorOptions& o) -> std::unique_ptr<frontend::Extractor> {
                                  const ModelInfo& m = variant(o, "aliked-n16", "aliked");
                                  const auto file = requireModelFile(m, o.models_dir);
                                  return std::make_unique<LearnedExtractor>(makeAlikedNetwork(m.name, file), o);
                                },
                                "ALIKED t16/n16/n16rot/n32 (Zhao et al. 2023), LibTorch");
    // RaCo's descriptors are ALIKED-n16's (needed only when descriptors are requested).
    frontend::registerExtractor(
        "raco", [](const frontend::ExtractorOptions& o) -> std::unique_ptr<frontend::Extractor> {
          const auto file = requireModelFile(variant(o, "raco", "raco"), o.models_dir);
          const auto describer =
              o.descriptors ? requireModelFile(modelInfo("aliked-n16"), o.models_dir) : std::filesystem::path();
          return std::make_unique<LearnedExtractor>(makeRacoNetwork(file, describer), o);
        },
        "RaCo keypoints + covariances (Shenoi et al. 2026), ALIKED-n16 descriptors, LibTorch");
    frontend::matcherRegistry().add(
        "lightglue",
        [](const frontend::MatcherOptions& o, const std::string& extractor) -> std::unique_ptr<frontend::Matcher> {
          return std::make_unique<LightGlueMatcher>(o, extractor);
        },
        "LightGlue (Lindenberger et al. 2023) / XFeat's LighterGlue, LibTorch");
  });
}

}  // namespace dlvins::dnn
