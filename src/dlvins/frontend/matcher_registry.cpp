// The matcher registry and makeMatcher, without built-ins.
// MERGE NOTE (branch lightglue): a stand-in until the lead's frontend_registry.cpp on main (with
// the built-in `nn` matcher) lands; on merge, keep main's definitions and delete this file (and its
// line in src/dlvins/CMakeLists.txt). lightglue registers itself in dnn::registerLearnedExtractors.
#include "dlvins/frontend/matcher.h"

namespace dlvins::frontend {

Registry<MatcherFactory>& matcherRegistry() {
  static Registry<MatcherFactory> r("matcher", "matcher.name");
  return r;
}

std::unique_ptr<Matcher> makeMatcher(const MatcherOptions& options, const std::string& extractor) {
  return matcherRegistry().get(options.name)(options, extractor);
}

}  // namespace dlvins::frontend
