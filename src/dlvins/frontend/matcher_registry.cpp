// The matcher registry and its built-in (nn); lightglue registers from dnn/.
#include "dlvins/config/option_registry.h"
#include "dlvins/frontend/match/nn_matcher.h"
#include "dlvins/frontend/matcher.h"

namespace dlvins::frontend {

MatchFeatures toMatchFeatures(const Keypoints& k, int width, int height) {
  MatchFeatures f;
  f.px = k.px;
  f.descriptors = k.descriptors;
  f.scales = k.scales;
  f.orientations = k.orientations;
  f.width = width;
  f.height = height;
  return f;
}

void describeOptions(config::OptionScope& s, MatcherOptions& o) {
  s.internal("name", "chosen by the tracker: lg -> lightglue, nn -> nn");
  s.add("checkpoint", o.checkpoint,
        "LightGlue weights: a file, or a model name from `dlvins models`; \"\" = the one for the extractor");
  s.add("models_dir", o.models_dir, "matcher checkpoints are looked for here first");
  s.add("filter_threshold", o.filter_threshold, "LightGlue: matches scoring below this are dropped")
      .atLeast(0.0)
      .atMost(1.0);
  s.add("depth_confidence", o.depth_confidence, "LightGlue early-exit confidence, -1 = off").atLeast(-1.0).atMost(1.0);
  s.add("width_confidence", o.width_confidence, "LightGlue point-pruning confidence, -1 = off").atLeast(-1.0).atMost(1.0);
  const auto off_or_fraction = [](const double& v) {
    return [&v]() -> std::string { return v == -1.0 || v > 0.0 ? "" : "must be -1 (off) or in (0, 1]"; };
  };
  s.check("depth_confidence", off_or_fraction(o.depth_confidence));
  s.check("width_confidence", off_or_fraction(o.width_confidence));
  s.add("max_keypoints", o.max_keypoints, "LightGlue: at most this many keypoints per image, 0 = all").atLeast(0);
  s.add("ratio", o.ratio, "nn: Lowe's ratio (nearest / second-nearest distance) below this").greaterThan(0.0).atMost(1.0);
  s.add("device", o.device, "matcher device: cpu or cuda").oneOf({"cpu", "cuda"});
  s.add("threads", o.threads, "matcher LibTorch intra-op threads, 0 = LibTorch's default").atLeast(0);
}

Registry<MatcherFactory>& matcherRegistry() {
  static Registry<MatcherFactory> r("matcher", "--matcher", [](Registry<MatcherFactory>& reg) {
    reg.add(
        "nn",
        [](const MatcherOptions& o, const std::string&) -> std::unique_ptr<Matcher> {
          return std::make_unique<NnMatcher>(o);
        },
        "mutual nearest neighbour + Lowe's ratio test on the descriptors (no weights)");
  });
  return r;
}

std::unique_ptr<Matcher> makeMatcher(const MatcherOptions& options, const std::string& extractor) {
  return matcherRegistry().get(options.name)(options, extractor);
}

}  // namespace dlvins::frontend
