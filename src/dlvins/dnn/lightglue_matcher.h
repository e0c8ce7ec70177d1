#pragma once
/// \file
/// frontend::Matcher on LightGlue / LighterGlue (dnn/lightglue.h). Torch-free header: registered
/// as `lightglue` by dnn::registerLearnedExtractors.

#include <filesystem>
#include <memory>
#include <string>

#include "dlvins/frontend/matcher.h"

namespace dlvins::dnn {

class LightGlue;

/// The catalog model a LightGlue matcher uses for `extractor` ("" when there is none):
/// superpoint -> superpoint_lightglue, aliked -> aliked_lightglue, xfeat -> xfeat-lighterglue,
/// raco -> raco_aliked_lightglue, sift -> sift_lightglue, disk -> disk_lightglue.
std::string defaultLightGlueModel(const std::string& extractor);
/// The descriptor size `extractor` gives (superpoint 256, xfeat 64, aliked / raco / disk / sift 128),
/// 0 when unknown.
int extractorDescriptorSize(const std::string& extractor);

class LightGlueMatcher : public frontend::Matcher {
 public:
  /// Resolves `options.checkpoint` (a file, a catalog model name, or "" = the extractor's default,
  /// looked up with requireModelFile) and loads it. InputError naming the file when its input size
  /// does not fit `extractor`'s descriptors (extractor "" = not checked here; matchBatch checks).
  /// LighterGlue (input 64) with the default adaptive options runs as upstream's LighterGlue does:
  /// no early exit, pruning at 0.95.
  LightGlueMatcher(const frontend::MatcherOptions& options, const std::string& extractor);
  ~LightGlueMatcher() override;

  std::string name() const override { return "lightglue"; }
  /// Keypoints are normalized by each image's width / height as upstream. InputError (field
  /// "width" / "keypoints" / "descriptors" / "scales") for a missing image size, a keypoint more
  /// than 1 px outside its image (features and image size do not belong together), a descriptor
  /// size other than the checkpoint's, or SIFT features without scales / orientations. With
  /// max_keypoints > 0 only the first max_keypoints rows of each image are used.
  std::vector<std::vector<frontend::Match>> matchBatch(
      const std::vector<std::pair<const frontend::MatchFeatures*, const frontend::MatchFeatures*>>& pairs) override;
  frontend::MatchStats lastStats() const override { return stats_; }

  const std::filesystem::path& file() const { return file_; }
  const LightGlue& network() const { return *net_; }

 private:
  std::filesystem::path file_;
  std::unique_ptr<LightGlue> net_;
  frontend::MatcherOptions options_;
  frontend::MatchStats stats_;
};

}  // namespace dlvins::dnn
