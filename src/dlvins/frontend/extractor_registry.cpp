#include <map>
#include <mutex>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "dlvins/core/error.h"
#include "dlvins/frontend/extract/gftt_extractor.h"
#include "dlvins/frontend/extractor.h"

namespace dlvins::frontend {
namespace {

std::map<std::string, ExtractorFactory>& registry() {
  // Built-in extractors: one line each.
  static std::map<std::string, ExtractorFactory> factories = {
      {"gftt", [](const ExtractorOptions& o) { return std::make_unique<GfttExtractor>(o); }},
  };
  return factories;
}

std::mutex& registryMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

void registerExtractor(const std::string& name, ExtractorFactory factory) {
  std::lock_guard lock(registryMutex());
  registry()[name] = std::move(factory);
}

std::vector<std::string> extractorNames() {
  std::lock_guard lock(registryMutex());
  std::vector<std::string> names;
  for (const auto& [name, factory] : registry()) names.push_back(name);
  return names;
}

std::unique_ptr<Extractor> makeExtractor(const std::string& name, const ExtractorOptions& options) {
  ExtractorFactory factory;
  {
    std::lock_guard lock(registryMutex());
    const auto it = registry().find(name);
    if (it != registry().end()) factory = it->second;
  }
  if (!factory)
    throw InputError(fmt::format("unknown extractor '{}' (known: {})", name, fmt::join(extractorNames(), ", ")),
                     {"", 0, "extractor"});
  return factory(options);
}

}  // namespace dlvins::frontend
