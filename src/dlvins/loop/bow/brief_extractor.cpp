#include "dlvins/loop/bow/brief_extractor.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"
#include "dlvins/core/split_mix64.h"

namespace dlvins::loop {
namespace {

std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>> makePattern(int patch_size) {
  const int r = patch_size / 2;
  const double sigma = patch_size / 5.0;
  SplitMix64 rng{kBriefPatternSeed};
  auto coordinate = [&] {
    for (;;) {
      // Box-Muller, one of the pair of normals.
      const double g = std::sqrt(-2.0 * std::log(rng.uniformOpen())) * std::cos(2.0 * M_PI * rng.uniformOpen());
      const long v = std::lround(sigma * g);
      if (v >= -r && v <= r) return static_cast<int>(v);
    }
  };
  std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>> pattern;
  pattern.reserve(256);
  while (pattern.size() < 256) {
    const int x1 = coordinate(), y1 = coordinate(), x2 = coordinate(), y2 = coordinate();
    if (x1 == x2 && y1 == y2) continue;
    pattern.emplace_back(Eigen::Vector2i(x1, y1), Eigen::Vector2i(x2, y2));
  }
  return pattern;
}

cv::Mat wrap(const Image8U& image) {
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
}

void requireGrey(const Image8U& image) {
  if (image.channels != 1 || image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    throw InputError(fmt::format("BRIEF needs a non-empty single-channel 8-bit image (got {}x{}, {} channels)",
                                 image.width, image.height, image.channels),
                     {"", 0, "image"});
}

}  // namespace

void describeOptions(config::OptionScope& s, BriefOptions& o) {
  s.add("patch_size", o.patch_size, "side of the square patch of the BRIEF test points [px] (odd)")
      .atLeast(5)
      .atMost(255)
      .oddValue();
  s.add("smoothing_sigma", o.smoothing_sigma, "Gaussian smoothing before the BRIEF tests, sigma [px] (0 = none)")
      .atLeast(0.0)
      .atMost(10.0);
  s.add("corner_min_distance_px", o.corner_min_distance_px, "minimum spacing of the GFTT corners described [px]")
      .atLeast(0.0);
  s.add("corner_quality", o.corner_quality, "GFTT quality level relative to the strongest corner [-]")
      .greaterThan(0.0)
      .atMost(1.0);
  s.add("corner_block_size", o.corner_block_size, "GFTT structure-tensor window [px]").atLeast(2);
}

BriefExtractor::BriefExtractor(BriefOptions options) : options_(options) {
  config::validateOptions("loop.brief", options_);
  kernel_radius_ = options_.smoothing_sigma > 0.0 ? static_cast<int>(std::ceil(3.0 * options_.smoothing_sigma)) : 0;
  margin_ = options_.patch_size / 2 + kernel_radius_;
  pattern_ = makePattern(options_.patch_size);
}

void BriefExtractor::compute(const Image8U& image, const std::vector<Eigen::Vector2d>& px,
                             std::vector<BriefDescriptor>& out, std::vector<bool>& valid) const {
  requireGrey(image);
  out.assign(px.size(), BriefDescriptor{});
  valid.assign(px.size(), false);
  if (px.empty()) return;

  // Smoothed into a per-thread buffer: first touch of fresh memory is slow here, so it is reused.
  thread_local cv::Mat smoothed;
  const cv::Mat src = wrap(image);
  if (kernel_radius_ > 0) {
    const int ksize = 2 * kernel_radius_ + 1;
    cv::GaussianBlur(src, smoothed, cv::Size(ksize, ksize), options_.smoothing_sigma, options_.smoothing_sigma,
                     cv::BORDER_REFLECT_101);
  } else {
    src.copyTo(smoothed);
  }
  const std::uint8_t* data = smoothed.ptr<std::uint8_t>(0);
  const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(smoothed.step[0]);

  std::array<std::ptrdiff_t, 256> off_p{}, off_q{};
  for (std::size_t j = 0; j < 256; ++j) {
    off_p[j] = pattern_[j].first.y() * stride + pattern_[j].first.x();
    off_q[j] = pattern_[j].second.y() * stride + pattern_[j].second.x();
  }
  const double lo = margin_, hi_x = image.width - 1 - margin_, hi_y = image.height - 1 - margin_;
  for (std::size_t k = 0; k < px.size(); ++k) {
    const double fx = std::round(px[k].x()), fy = std::round(px[k].y());
    if (!(fx >= lo && fx <= hi_x && fy >= lo && fy <= hi_y)) continue;  // also rejects NaN
    const std::uint8_t* centre = data + static_cast<std::ptrdiff_t>(fy) * stride + static_cast<std::ptrdiff_t>(fx);
    BriefDescriptor d{};
    for (std::size_t j = 0; j < 256; ++j)
      if (centre[off_p[j]] < centre[off_q[j]]) d[j >> 6] |= std::uint64_t{1} << (j & 63);
    out[k] = d;
    valid[k] = true;
  }
}

void BriefExtractor::detectAndCompute(const Image8U& image, int max_corners, std::vector<Eigen::Vector2d>& px,
                                      std::vector<BriefDescriptor>& out) const {
  requireGrey(image);
  px.clear();
  out.clear();
  if (max_corners <= 0 || image.width <= 2 * margin_ || image.height <= 2 * margin_) return;
  thread_local cv::Mat mask;
  mask.create(image.height, image.width, CV_8UC1);
  mask.setTo(0);
  mask(cv::Rect(margin_, margin_, image.width - 2 * margin_, image.height - 2 * margin_)).setTo(255);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(wrap(image), corners, max_corners, options_.corner_quality, options_.corner_min_distance_px,
                          mask, options_.corner_block_size, false);
  std::vector<Eigen::Vector2d> candidates;
  candidates.reserve(corners.size());
  for (const auto& c : corners) candidates.emplace_back(c.x, c.y);
  std::vector<BriefDescriptor> descriptors;
  std::vector<bool> valid;
  compute(image, candidates, descriptors, valid);
  px.reserve(candidates.size());
  out.reserve(candidates.size());
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    if (!valid[k]) continue;
    px.push_back(candidates[k]);
    out.push_back(descriptors[k]);
  }
}

}  // namespace dlvins::loop
