#include "dlvins/frontend/extract/sift_extractor.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <utility>

#include <fmt/format.h>
#include <opencv2/features2d.hpp>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"

namespace dlvins::frontend {
namespace {

// LightGlue's OpenCV SIFT settings (lightglue/sift.py): COLMAP's peak threshold, Lowe's edge ratio,
// and its num_octaves = 4 passed as OpenCV's layers per octave.
constexpr int kOctaveLayers = 4;
constexpr double kContrastThreshold = 0.0066667;
constexpr double kEdgeThreshold = 10.0;
constexpr double kSigma = 1.6;
constexpr float kRootSiftEps = 1e-6f;

/// RootSIFT of one row in place: L1-normalize, clip at eps, square root, L2-normalize.
void rootSift(float* d, int n) {
  double l1 = 0.0;
  for (int i = 0; i < n; ++i) l1 += std::abs(d[i]);
  const double inv_l1 = 1.0 / std::max(l1, static_cast<double>(kRootSiftEps));
  double l2 = 0.0;
  for (int i = 0; i < n; ++i) {
    d[i] = std::sqrt(std::max(static_cast<float>(std::abs(d[i]) * inv_l1), kRootSiftEps));
    l2 += static_cast<double>(d[i]) * d[i];
  }
  const float inv_l2 = static_cast<float>(1.0 / std::max(std::sqrt(l2), static_cast<double>(kRootSiftEps)));
  for (int i = 0; i < n; ++i) d[i] *= inv_l2;
}

}  // namespace

SiftExtractor::SiftExtractor(const ExtractorOptions& options) : options_(options) {
  config::validateOptions("extractor", options_);
}

Keypoints SiftExtractor::extract(const Image8U& image, int max_keypoints, const Mask* mask) {
  Keypoints out;
  if (max_keypoints <= 0 || image.empty()) return out;
  if (image.channels != 1) throw InputError("sift needs a grey image", {"", 0, "image"});
  if (mask && (mask->width != image.width || mask->height != image.height ||
               mask->pixels.size() != static_cast<std::size_t>(image.width) * image.height))
    throw InputError(fmt::format("mask is {}x{}, the image {}x{}", mask->width, mask->height, image.width, image.height),
                     {"", 0, "mask"});
  const cv::Mat img(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat cv_mask;
  if (mask) cv_mask = cv::Mat(mask->height, mask->width, CV_8UC1, const_cast<std::uint8_t*>(mask->pixels.data()));
  // One detector per call: cv::SIFT keeps no state between images, and creating it is cheap.
  const cv::Ptr<cv::SIFT> sift = cv::SIFT::create(0, kOctaveLayers, kContrastThreshold, kEdgeThreshold, kSigma);
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  // OpenCV's own mask test (at its shifted position) only saves descriptor work; ours below decides.
  if (options_.descriptors)
    sift->detectAndCompute(img, cv_mask, kps, desc);
  else
    sift->detect(img, kps, cv_mask);

  // Candidates in our pixel convention, one per pixel, where our mask allows.
  struct Candidate {
    int index;
    Eigen::Vector2d px;
  };
  std::map<std::pair<int, int>, Candidate> by_pixel;
  for (int i = 0; i < static_cast<int>(kps.size()); ++i) {
    const Eigen::Vector2d px(kps[i].pt.x - kOpenCvOffsetPx, kps[i].pt.y - kOpenCvOffsetPx);
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    if (u < 0 || v < 0 || u >= image.width || v >= image.height) continue;
    if (mask && mask->pixels[static_cast<std::size_t>(v) * mask->width + u] != 255) continue;
    auto [it, fresh] = by_pixel.try_emplace({v, u}, Candidate{i, px});
    if (fresh) continue;
    const cv::KeyPoint& held = kps[it->second.index];
    const cv::KeyPoint& now = kps[i];
    if (now.response > held.response || (now.response == held.response && std::abs(now.angle) < std::abs(held.angle)))
      it->second = Candidate{i, px};
  }
  std::vector<Candidate> kept;
  kept.reserve(by_pixel.size());
  for (const auto& [key, c] : by_pixel) kept.push_back(c);
  // Best first; ties by position so the order does not depend on OpenCV's internal order.
  std::sort(kept.begin(), kept.end(), [&](const Candidate& a, const Candidate& b) {
    const float ra = kps[a.index].response, rb = kps[b.index].response;
    if (ra != rb) return ra > rb;
    return std::make_pair(a.px.y(), a.px.x()) < std::make_pair(b.px.y(), b.px.x());
  });
  if (static_cast<int>(kept.size()) > max_keypoints) kept.resize(static_cast<std::size_t>(max_keypoints));
  if (kept.empty()) return out;

  const float best = kps[kept.front().index].response;
  const bool with_desc = options_.descriptors && desc.rows == static_cast<int>(kps.size()) && desc.cols > 0;
  if (with_desc) out.descriptors.resize(static_cast<Eigen::Index>(kept.size()), desc.cols);
  out.px.reserve(kept.size());
  out.scores.reserve(kept.size());
  out.scales.reserve(kept.size());
  out.orientations.reserve(kept.size());
  for (std::size_t k = 0; k < kept.size(); ++k) {
    const cv::KeyPoint& kp = kps[kept[k].index];
    out.px.push_back(kept[k].px);
    out.scores.push_back(best > 0.0f ? std::clamp(kp.response / best, 0.0f, 1.0f) : 1.0f);
    out.scales.push_back(kp.size);
    constexpr float kTwoPi = static_cast<float>(2.0 * std::numbers::pi);
    float angle = kp.angle < 0.0f ? 0.0f : kp.angle * static_cast<float>(std::numbers::pi / 180.0);  // -1 = none
    if (angle >= kTwoPi) angle -= kTwoPi;
    out.orientations.push_back(angle);
    if (with_desc) {
      const cv::Mat row = desc.row(kept[k].index);
      std::vector<float> d(row.begin<float>(), row.end<float>());
      rootSift(d.data(), static_cast<int>(d.size()));
      out.descriptors.row(static_cast<Eigen::Index>(k)) =
          Eigen::Map<const Eigen::RowVectorXf>(d.data(), static_cast<Eigen::Index>(d.size()));
    }
  }
  return out;
}

}  // namespace dlvins::frontend
