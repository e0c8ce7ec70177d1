#include "dlvins/dnn/learned_extractors.h"

#include <mutex>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/learned_extractor.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/dnn/xfeat.h"
#include "dlvins/frontend/extractor.h"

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
                                });
    // superpoint: frontend::registerExtractor("superpoint", ...);   (SuperPoint helper)
    // aliked:     frontend::registerExtractor("aliked", ...);       (ALIKED helper; variants aliked-n16 ...)
    // raco:       frontend::registerExtractor("raco", ...);         (RaCo helper)
  });
}

}  // namespace dlvins::dnn
