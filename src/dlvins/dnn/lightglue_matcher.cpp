#include "dlvins/dnn/lightglue_matcher.h"

#include <algorithm>

#include <c10/core/InferenceMode.h>
#include <fmt/format.h>
#include <torch/torch.h>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/lightglue.h"
#include "dlvins/dnn/model_catalog.h"
#include "dlvins/dnn/preprocess.h"

namespace dlvins::dnn {
namespace {

namespace fs = std::filesystem;

fs::path resolveCheckpoint(const frontend::MatcherOptions& o, const std::string& extractor) {
  if (o.checkpoint.empty()) {
    const std::string model = defaultLightGlueModel(extractor);
    if (model.empty())
      throw InputError(fmt::format("no LightGlue checkpoint is known for extractor '{}'; set matcher.checkpoint "
                                   "(superpoint, aliked, xfeat, raco, sift and disk have defaults)",
                                   extractor),
                       {"", 0, "matcher.checkpoint"});
    return requireModelFile(modelInfo(model), o.models_dir, "matcher");
  }
  if (fs::is_regular_file(o.checkpoint)) return o.checkpoint;
  for (const auto& m : knownModels())
    if (m.name == o.checkpoint) return requireModelFile(m, o.models_dir, "matcher");
  throw InputError(fmt::format("'{}' is neither a file nor a known model (dlvins models lists them)", o.checkpoint),
                   {"", 0, "matcher.checkpoint"});
}

LightGlueImage toImage(const frontend::MatchFeatures& f, const LightGlue& net, int max_keypoints) {
  const auto n = static_cast<int64_t>(max_keypoints > 0 ? std::min<std::size_t>(f.size(), max_keypoints) : f.size());
  LightGlueImage im;
  const int kdim = net.config().add_scale_ori ? 4 : 2;
  if (n > 0 && (f.width <= 0 || f.height <= 0))
    throw InputError(
        fmt::format("image size {}x{}: the matcher needs the size the keypoints belong to", f.width, f.height),
        {"", 0, "width"});
  if (f.descriptors.rows() < n)
    throw InputError(fmt::format("{} keypoints but {} descriptors", f.size(), f.descriptors.rows()),
                     {"", 0, "descriptors"});
  if (kdim == 4 && (static_cast<int64_t>(f.scales.size()) < n || static_cast<int64_t>(f.orientations.size()) < n))
    throw InputError("this LightGlue (SIFT's) needs keypoint scales and orientations", {"", 0, "scales"});
  im.keypoints = torch::empty({n, kdim});
  auto k = im.keypoints.accessor<float, 2>();
  const double sx = f.width / 2.0, sy = f.height / 2.0, scale = std::max(f.width, f.height) / 2.0;
  for (int64_t i = 0; i < n; ++i) {
    const auto& p = f.px[static_cast<std::size_t>(i)];
    if (!(p.x() >= -1.0 && p.y() >= -1.0 && p.x() <= f.width && p.y() <= f.height))
      throw InputError(fmt::format("keypoint {} at ({:.1f}, {:.1f}) px lies outside its {}x{} image", i, p.x(), p.y(),
                                   f.width, f.height),
                       {"", 0, "keypoints"});
    k[i][0] = static_cast<float>((p.x() - sx) / scale);
    k[i][1] = static_cast<float>((p.y() - sy) / scale);
    if (kdim == 4) {
      k[i][2] = f.scales[static_cast<std::size_t>(i)];
      k[i][3] = f.orientations[static_cast<std::size_t>(i)];
    }
  }
  const auto cols = f.descriptors.cols();
  if (n == 0) {
    im.descriptors = torch::zeros({0, cols});
    return im;
  }
  // Eigen is column-major: its N x D matrix is torch's [D, N] (rows = keypoints after .t()).
  const auto all =
      torch::from_blob(const_cast<float*>(f.descriptors.data()), {cols, f.descriptors.rows()}, torch::kFloat32);
  im.descriptors = all.narrow(1, 0, n).t();
  return im;
}

}  // namespace

std::string defaultLightGlueModel(const std::string& extractor) {
  if (extractor == "superpoint") return "superpoint_lightglue";
  if (extractor == "aliked") return "aliked_lightglue";
  if (extractor == "xfeat") return "xfeat-lighterglue";
  if (extractor == "raco") return "raco_aliked_lightglue";
  if (extractor == "sift") return "sift_lightglue";
  if (extractor == "disk") return "disk_lightglue";
  return "";
}

int extractorDescriptorSize(const std::string& extractor) {
  if (extractor == "superpoint") return 256;
  if (extractor == "xfeat") return 64;
  if (extractor == "aliked" || extractor == "raco" || extractor == "disk" || extractor == "sift") return 128;
  return 0;
}

LightGlueMatcher::LightGlueMatcher(const frontend::MatcherOptions& options, const std::string& extractor)
    : options_(options) {
  if (options.device != "cpu") throw InputError("LightGlue runs on the CPU only for now", {"", 0, "matcher.device"});
  config::validateOptions("matcher", options);
  checkThreads(options.threads, "matcher.threads");
  file_ = resolveCheckpoint(options, extractor);
  LightGlueConfig thresholds;
  thresholds.filter_threshold = options.filter_threshold;
  thresholds.depth_confidence = options.depth_confidence;
  thresholds.width_confidence = options.width_confidence;
  net_ = LightGlue::fromFile(file_, thresholds);
  const frontend::MatcherOptions defaults;
  if (net_->config().input_dim == 64 && net_->config().descriptor_dim == 96 &&
      options.depth_confidence == defaults.depth_confidence && options.width_confidence == defaults.width_confidence)
    net_->setAdaptive(-1, 0.95);  // verlab's LighterGlue configuration
  const int expected = extractorDescriptorSize(extractor);
  if (expected > 0 && expected != net_->config().input_dim)
    throw InputError(fmt::format("this LightGlue takes {}-d descriptors, extractor '{}' gives {}-d",
                                 net_->config().input_dim, extractor, expected),
                     {file_.string(), 0, "matcher.checkpoint"});
}

LightGlueMatcher::~LightGlueMatcher() = default;

std::vector<std::vector<frontend::Match>> LightGlueMatcher::matchBatch(
    const std::vector<std::pair<const frontend::MatchFeatures*, const frontend::MatchFeatures*>>& pairs) {
  c10::InferenceMode guard;
  const ScopedThreads threads(options_.threads);
  std::vector<std::pair<LightGlueImage, LightGlueImage>> in;
  in.reserve(pairs.size());
  for (const auto& [a, b] : pairs)
    in.emplace_back(toImage(*a, *net_, options_.max_keypoints), toImage(*b, *net_, options_.max_keypoints));
  const auto results = net_->match(in);
  std::vector<std::vector<frontend::Match>> out(results.size());
  stats_ = {};
  for (std::size_t p = 0; p < results.size(); ++p) {
    const auto& r = results[p];
    stats_.layers = std::max(stats_.layers, r.layers);
    for (std::size_t k = 0; k < r.i.size(); ++k) out[p].push_back({r.i[k], r.j[k], r.scores[k]});
  }
  return out;
}

}  // namespace dlvins::dnn
