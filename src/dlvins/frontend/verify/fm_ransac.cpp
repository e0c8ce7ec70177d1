#include "dlvins/frontend/verify/fm_ransac.h"

#include <opencv2/calib3d.hpp>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/virtual_focal.h"

namespace dlvins::frontend {

FmRansacVerifier::FmRansacVerifier(const VerifierOptions& options) : options_(options) {
  config::validateOptions("verifier", options_);
}

std::vector<bool> FmRansacVerifier::inliers(const std::vector<Eigen::Vector3d>& a,
                                            const std::vector<Eigen::Vector3d>& b) {
  if (a.size() != b.size() || static_cast<int>(a.size()) < options_.min_points) return {};
  const auto plane = [](const Eigen::Vector3d& f) {
    return cv::Point2f(static_cast<float>(kVirtualFocalPx * f.x() / f.z()),
                       static_cast<float>(kVirtualFocalPx * f.y() / f.z()));
  };
  std::vector<cv::Point2f> pa, pb;
  pa.reserve(a.size());
  pb.reserve(b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    pa.push_back(plane(a[k]));
    pb.push_back(plane(b[k]));
  }
  std::vector<uchar> mask;
  cv::findFundamentalMat(pa, pb, cv::FM_RANSAC, options_.threshold_px, options_.confidence, mask);
  if (mask.size() != a.size()) return {};  // degenerate: OpenCV found no model
  return std::vector<bool>(mask.begin(), mask.end());
}

}  // namespace dlvins::frontend
