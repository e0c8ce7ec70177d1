#include "dlvins/frontend/extract/gftt_extractor.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace dlvins::frontend {

Keypoints GfttExtractor::extract(const Image8U& image, int max_keypoints, const Mask* mask) {
  Keypoints out;
  if (max_keypoints <= 0 || image.empty()) return out;
  const cv::Mat img(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat cv_mask;
  if (mask) cv_mask = cv::Mat(mask->height, mask->width, CV_8UC1, const_cast<std::uint8_t*>(mask->pixels.data()));
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(img, corners, max_keypoints, options_.quality_level, options_.min_distance_px, cv_mask,
                          options_.block_size, false);
  if (corners.empty()) return out;
  // Score: the minimum eigenvalue of the structure tensor, relative to the strongest corner.
  cv::Mat eig;
  cv::cornerMinEigenVal(img, eig, options_.block_size, 3);
  float best = 0.0f;
  std::vector<float> raw;
  for (const auto& c : corners) {
    const float v = eig.at<float>(cvRound(c.y), cvRound(c.x));
    raw.push_back(v);
    best = std::max(best, v);
  }
  for (std::size_t k = 0; k < corners.size(); ++k) {
    out.px.emplace_back(corners[k].x, corners[k].y);
    out.scores.push_back(best > 0.0f ? std::clamp(raw[k] / best, 0.0f, 1.0f) : 1.0f);
  }
  return out;
}

}  // namespace dlvins::frontend
